"""A shared store on a real PostgreSQL server: concurrent writers, kill -9, racing titles,
migrations, database roles and hostile names.

The server is the throw-away cluster of ``.ci/start_postgres.sh`` (``$PHYSVAL_TEST_PG_URL``, a
superuser URL); every test gets a fresh database. Without it these tests skip and say why.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
import sqlalchemy as sa
from sqlalchemy.engine import make_url

from physval_data.errors import StoreError
from physval_data.store import Store
from physval_data.store.access import grant
from physval_data.store.catalog import locate
from physval_data.store.migrate import MIGRATIONS

DATA = Path(__file__).parent / "data"
PHYSVAL = [sys.executable, "-m", "physval_data.cli"]


def _admin_url() -> str:
    url = os.environ.get("PHYSVAL_TEST_PG_URL")
    if not url:
        pytest.skip("no PostgreSQL server: PHYSVAL_TEST_PG_URL is unset (.ci/start_postgres.sh"
                    " starts one)")
    pytest.importorskip("psycopg", reason="the [shared] extra (psycopg) is not installed")
    try:
        engine = sa.create_engine(make_url(url).set(drivername="postgresql+psycopg"),
                                  connect_args={"connect_timeout": 3})
        with engine.connect():
            pass
        engine.dispose()
    except Exception as exc:  # noqa: BLE001 - any failure means: no server to test against
        pytest.skip(f"PostgreSQL at {url} is unreachable: {str(exc).splitlines()[0]}")
    return url


def _admin(url: str, database: str = "postgres") -> sa.Engine:
    return sa.create_engine(make_url(url).set(drivername="postgresql+psycopg",
                                              database=database),
                            isolation_level="AUTOCOMMIT", poolclass=sa.pool.NullPool)


@pytest.fixture
def pg(tmp_path, monkeypatch) -> str:
    """A fresh empty database; returns its URL. ``$PHYSVAL_OBJECTS`` points into tmp_path."""
    admin_url = _admin_url()
    name = f"physval_{uuid.uuid4().hex[:12]}"
    with _admin(admin_url).connect() as con:
        con.execute(sa.text(f'CREATE DATABASE "{name}"'))
    monkeypatch.setenv("PHYSVAL_OBJECTS", str(tmp_path / "objects"))
    yield make_url(admin_url).set(database=name).render_as_string(hide_password=False)
    with _admin(admin_url).connect() as con:
        con.execute(sa.text(f'DROP DATABASE "{name}" WITH (FORCE)'))


def _campaigns(root: Path, titles: list[str], tweak: float = 0.0) -> list[Path]:
    """Copies of tests/data/pet_clamp_a under other titles (and readings moved by ``tweak``)."""
    base = (DATA / "pet_clamp_a" / "campaign.toml").read_text()
    measurements = (DATA / "pet_clamp_a" / "measurements.csv").read_text()
    folders = []
    for k, title in enumerate(titles):
        folder = root / f"c{k}"
        folder.mkdir(parents=True)
        escaped = title.replace("\\", "\\\\").replace('"', '\\"')
        (folder / "campaign.toml").write_text(
            base.replace('title = "PET strips, clamp A"', f'title = "{escaped}"'))
        (folder / "samples.csv").write_text((DATA / "pet_clamp_a" / "samples.csv").read_text())
        (folder / "measurements.csv").write_text(
            measurements.replace("13.316", f"{13.316 + tweak:.3f}"))
        folders.append(folder)
    return folders


def _ingest(url: str, folders: list[Path]) -> subprocess.Popen:
    return subprocess.Popen(PHYSVAL + ["--store", url, "ingest", *map(str, folders)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _counts(url: str) -> dict[str, int]:
    with _admin(url, make_url(url).database).connect() as con:
        return {name: con.execute(sa.text(sql)).scalar_one() for name, sql in {
            "campaigns": "SELECT count(*) FROM campaigns",
            "samples": "SELECT count(*) FROM samples",
            "datasets": "SELECT count(*) FROM datasets",
            "objects": "SELECT count(DISTINCT sha256) FROM datasets",
            "duplicate_versions": "SELECT count(*) FROM (SELECT title, version FROM campaigns"
                                  " GROUP BY title, version HAVING count(*) > 1) d",
            "duplicate_contents": "SELECT count(*) FROM (SELECT title, digest FROM campaigns"
                                  " GROUP BY title, digest HAVING count(*) > 1) d",
        }.items()}


def _check_clean(url: str, objects: Path) -> None:
    run = subprocess.run(PHYSVAL + ["--store", url, "check"], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0 and "consistent" in run.stdout, run.stderr
    counts = _counts(url)
    files = sorted(p.stem for p in objects.glob("??/*.nc"))
    assert len(files) == counts["objects"]  # no row without its file, no file without a row
    assert counts["duplicate_versions"] == counts["duplicate_contents"] == 0


@pytest.mark.slow  # hundreds of ingests in subprocesses
def test_eight_concurrent_writers_of_25_campaigns_each(pg, tmp_path):
    folders = _campaigns(tmp_path / "c", [f"lab {w} campaign {k}" for w in range(8)
                                          for k in range(25)])
    writers = [_ingest(pg, folders[25 * w:25 * (w + 1)]) for w in range(8)]  # on an empty db
    for writer in writers:
        assert writer.wait(timeout=600) == 0, writer.stderr.read()
    _check_clean(pg, tmp_path / "objects")
    counts = _counts(pg)
    assert counts["campaigns"] == counts["datasets"] == counts["objects"] == 200
    assert counts["samples"] == 200  # one sample per campaign
    store = Store(pg)
    assert sorted(e.title for e in store.entries(kind="measured")) == sorted(
        f"lab {w} campaign {k}" for w in range(8) for k in range(25))
    assert {e.version for e in store.entries()} == {1}
    assert {e.submitter for e in store.entries()} == {make_url(pg).username}


@pytest.mark.slow  # hundreds of ingests in subprocesses
def test_writers_killed_at_random_moments_leave_a_consistent_store(pg, tmp_path):
    folders = _campaigns(tmp_path / "c", [f"killed campaign {k}" for k in range(25)])
    survivor_folders = _campaigns(tmp_path / "s", [f"survivor campaign {k}" for k in range(25)])
    Store(pg)  # the catalog exists, so the kills land inside ingest work
    rng = random.Random(15)
    for _ in range(3):
        victim, survivor = _ingest(pg, folders), _ingest(pg, survivor_folders)
        time.sleep(rng.uniform(1.0, 5.0))
        victim.send_signal(signal.SIGKILL)
        victim.wait()
        assert survivor.wait(timeout=600) == 0, survivor.stderr.read()
        _check_clean(pg, tmp_path / "objects")
    rerun = _ingest(pg, folders)
    assert rerun.wait(timeout=600) == 0, rerun.stderr.read()
    _check_clean(pg, tmp_path / "objects")
    counts = _counts(pg)
    assert counts["campaigns"] == counts["datasets"] == counts["samples"] == 50
    assert list((tmp_path / "objects" / "tmp").iterdir()) == []


@pytest.mark.slow  # hundreds of ingests in subprocesses
def test_two_writers_racing_on_the_same_titles_get_versions_one_and_two(pg, tmp_path):
    titles = [f"contested {k}" for k in range(12)]
    first = _campaigns(tmp_path / "a", titles)
    second = _campaigns(tmp_path / "b", titles, tweak=0.01)
    Store(pg)
    # each writer sends both contents of every title, in opposite orders
    a, b = _ingest(pg, first + second), _ingest(pg, second + first)
    assert a.wait(timeout=600) == 0, a.stderr.read()
    assert b.wait(timeout=600) == 0, b.stderr.read()
    _check_clean(pg, tmp_path / "objects")
    rows = Store(pg).campaign_rows()
    assert len(rows) == 24
    for title in titles:
        mine = [r for r in rows if r["title"] == title]
        assert sorted(r["version"] for r in mine) == [1, 2]
        assert len({r["digest"] for r in mine}) == 2


def test_the_database_itself_refuses_a_second_row_for_the_same_content(pg):
    store = Store(pg)
    row = {"title": "t", "protocol": "cantilever", "digest": "d", "synthetic": 0,
           "created": "now"}
    with store.engine.begin() as con:
        con.execute(sa.text("INSERT INTO campaigns (title, protocol, version, digest,"
                            " synthetic, created) VALUES (:title, :protocol, 1, :digest,"
                            " :synthetic, :created)"), row)
    with pytest.raises(sa.exc.IntegrityError, match="campaigns_title_digest"), \
            store.engine.begin() as con:
        con.execute(sa.text("INSERT INTO campaigns (title, protocol, version, digest,"
                            " synthetic, created) VALUES (:title, :protocol, 2, :digest,"
                            " :synthetic, :created)"), row)


def test_an_older_schema_names_the_migration_to_run(pg):
    from alembic import command
    from alembic.config import Config

    engine = sa.create_engine(locate(pg).url)
    with engine.begin() as con:
        config = Config()
        config.set_main_option("script_location", str(MIGRATIONS))
        config.attributes["connection"] = con
        command.upgrade(config, "0001")
    run = subprocess.run(PHYSVAL + ["--store", pg, "list"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    (line,) = run.stderr.strip().splitlines()
    assert "catalog schema revision 0001 is older than this physval's (0002)" in line
    assert "run 'physval --store URL migrate' (migration 0002)" in line
    run = subprocess.run(PHYSVAL + ["--store", pg, "migrate"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0 and "schema 0001 -> 0002" in run.stdout, run.stderr
    assert Store(pg).entries() == []


def _role(pg: str, role: str, write: bool) -> str:
    """Create a login role with the rights of a writer or of the server; its URL."""
    with _admin(pg, make_url(pg).database).connect() as con:
        con.execute(sa.text(f'CREATE ROLE "{role}" LOGIN'))
    grant(sa.create_engine(locate(pg).url, poolclass=sa.pool.NullPool), role, write=write)
    return make_url(pg).set(username=role).render_as_string(hide_password=False)


def _drop_roles(pg: str, *roles: str) -> None:
    with _admin(pg, make_url(pg).database).connect() as con:
        for role in roles:
            con.execute(sa.text(f'DROP OWNED BY "{role}"'))
    with _admin(pg).connect() as con:
        for role in roles:
            con.execute(sa.text(f'DROP ROLE "{role}"'))


def test_the_server_role_cannot_write_and_writers_are_recorded(pg, tmp_path):
    Store(pg)
    suffix = uuid.uuid4().hex[:8]
    lab, server = f"lab_a_{suffix}", f"leaderboard_{suffix}"
    lab_url, server_url = _role(pg, lab, write=True), _role(pg, server, write=False)
    try:
        run = subprocess.run(PHYSVAL + ["--store", lab_url, "ingest",
                                        str(DATA / "pet_clamp_a")],
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        reader = Store(server_url, readonly=True)
        (entry,) = reader.entries()
        assert entry.submitter == lab and reader.campaign_rows()[0]["submitter"] == lab
        starlette = pytest.importorskip("starlette.testclient")
        from physval_data.server import create_app

        (campaign,) = starlette.TestClient(create_app(reader)).get("/api/campaigns").json()
        assert campaign["submitter"] == lab and campaign["measured_dataset"] == entry.id
        # the role's own rights refuse it, on a connection without any read-only option
        plain = sa.create_engine(locate(server_url).url, poolclass=sa.pool.NullPool)
        for statement in ("INSERT INTO campaigns (title, protocol, version, digest, synthetic,"
                          " created) VALUES ('x', 'cantilever', 9, 'x', 0, 'now')",
                          "DELETE FROM datasets", "UPDATE campaigns SET title = 'x'"):
            with pytest.raises(sa.exc.DBAPIError, match="read-only transaction|permission"
                               " denied"), plain.begin() as con:
                con.execute(sa.text(statement))
            with pytest.raises(sa.exc.ProgrammingError, match="permission denied"), \
                    plain.connect() as con:
                con.execute(sa.text("SET TRANSACTION READ WRITE"))  # lift the default
                con.execute(sa.text(statement))
                con.commit()
        # a writer may not rewrite history either
        with pytest.raises(sa.exc.ProgrammingError, match="permission denied"), \
                sa.create_engine(locate(lab_url).url).begin() as con:
            con.execute(sa.text("UPDATE campaigns SET title = 'rewritten'"))
        with pytest.raises(StoreError, match="read-only"):
            reader.put_result(reader.get(entry.id), "score", campaign_id=None, solver="x",
                              variant={}, input_digest="d")
    finally:
        _drop_roles(pg, lab, server)


HOSTILE = ["'); DROP TABLE campaigns; --", "../../../../etc/passwd", "x\" OR 1=1 --",
           "%s %(x)s {0} $1 \\x00", "Robert'); DELETE FROM datasets WHERE ('1'='1"]


@pytest.mark.slow  # ingests in subprocesses against PostgreSQL (~18 s)
def test_hostile_titles_and_sample_ids_are_data(pg, tmp_path):
    folders = _campaigns(tmp_path / "c", HOSTILE)
    samples = (DATA / "pet_clamp_a" / "samples.csv").read_text()
    measurements = (DATA / "pet_clamp_a" / "measurements.csv").read_text()
    for folder, name in zip(folders, HOSTILE, strict=True):
        sample = name.replace(",", ";").replace('"', "'")
        (folder / "samples.csv").write_text(samples.replace("PET-1,", f'"{sample}",'))
        (folder / "measurements.csv").write_text(measurements.replace("PET-1,", f'"{sample}",'))
    run = subprocess.run(PHYSVAL + ["--store", pg, "ingest", *map(str, folders)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    store = Store(pg)
    assert sorted(r["title"] for r in store.campaign_rows()) == sorted(HOSTILE)
    objects = (tmp_path / "objects").resolve()
    for entry in store.entries():
        assert store.file_path(entry).resolve().parent.parent == objects
        sample = store.sample_rows(entry.campaign_id)[0][0]
        assert store.get(entry.id)["sample"].values.tolist() == [sample]
    assert _counts(pg)["datasets"] == len(HOSTILE)
    _check_clean(pg, tmp_path / "objects")


@pytest.mark.slow  # two pushes of the bundled campaigns in subprocesses (~17 s)
def test_push_into_the_shared_store_twice_changes_nothing(pg, tmp_path):
    from physval_data.ingest import ingest_campaign

    Store(pg)
    with pytest.raises(StoreError, match="belongs to postgresql database"):
        Store(tmp_path / "local", objects=tmp_path / "objects")  # the shared store's files
    local = Store(tmp_path / "local", objects=tmp_path / "local" / "objects")

    for folder in _campaigns(tmp_path / "c", ["pushed one", "pushed two"]):
        ingest_campaign(folder, local)
    run = [*PHYSVAL, "push", str(local.path), "--to", pg]
    first = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0 and "2 new, 0 already there" in first.stdout, first.stderr
    counts = _counts(pg)
    second = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0 and "0 new, 2 already there" in second.stdout, second.stderr
    assert _counts(pg) == counts and counts["campaigns"] == counts["datasets"] == 2
    shared = Store(pg)
    assert sorted(e.sha256 for e in shared.entries()) == sorted(e.sha256 for e in local.entries())
    _check_clean(pg, tmp_path / "objects")
