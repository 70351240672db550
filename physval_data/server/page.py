"""The leaderboard page: static HTML and script; every value arrives through the JSON API and
is inserted as text (``textContent``), never as markup."""

PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>physval leaderboard</title>
<style>
body { font: 14px system-ui, sans-serif; margin: 1.5em; }
table { border-collapse: collapse; width: 100%; }
th, td { border-bottom: 1px solid #ddd; padding: 4px 8px; text-align: left; }
th { cursor: pointer; background: #f6f8fa; user-select: none; }
th[aria-sort=ascending]::after { content: " \\25B2"; }
th[aria-sort=descending]::after { content: " \\25BC"; }
button.grade { border: 0; border-radius: 3px; padding: 2px 10px; cursor: pointer; }
.pass { background: #2da44e; color: white; } .OK { background: #d4a72c; }
.fail { background: #cf222e; color: white; }
.syn { color: #cf222e; font-weight: 600; font-size: 11px; margin-left: 4px; }
.notice.synthetic { border: 1px solid #cf222e; background: #ffebe9; font-weight: 600;
  padding: 6px 10px; margin: 4px 0; }
#controls { margin: 1em 0; display: flex; gap: 1em; flex-wrap: wrap; }
dialog { width: 80vw; max-width: 1000px; } dialog img { max-width: 100%; }
dialog iframe { width: 100%; height: 40vh; border: 1px solid #ddd; }
</style></head>
<body data-state="loading">
<h1>physval leaderboard</h1>
<div id="notices"></div>
<div id="controls">
  <label>search <input id="q" type="search" placeholder="solver, campaign, variant"></label>
  <label>protocol <select id="protocol"><option value="">all</option></select></label>
  <label>solver <select id="solver"><option value="">all</option></select></label>
  <label>grade <select id="grade"><option value="">all</option><option>pass</option>
    <option>OK</option><option>fail</option></select></label>
  <label><input id="hide-synthetic" type="checkbox"> hide synthetic campaigns</label>
  <span id="count"></span>
</div>
<table id="grades"><thead><tr>
  <th data-key="solver">solver</th><th data-key="variant">variant</th>
  <th data-key="protocol">protocol</th><th data-key="campaign">campaign</th>
  <th data-key="grade">grade</th><th data-key="max_abs_E_over_uval">max |E|/u_val</th>
  <th data-key="n_points">points</th><th data-key="submitter">submitter</th>
</tr></thead><tbody></tbody></table>
<dialog id="cell"><h2 id="cell-title"></h2>
  <img id="cell-figure" alt="figure of this grade">
  <h3>Diagnosis of the campaign</h3><div id="cell-diagnosis"></div>
  <form method="dialog"><button>close</button></form></dialog>
<script>
"use strict";
let rows = [], sortKey = "solver", sortDir = 1;
const $ = id => document.getElementById(id);
const variantText = v => Object.entries(v).map(([k, x]) => k + "=" + x).join(" ");
const campaignText = r => r.title + " v" + r.version;
const cellValue = (r, key) => key === "variant" ? variantText(r.variant)
  : key === "campaign" ? campaignText(r) : r[key];
function text(tag, value, cls) {
  const e = document.createElement(tag); e.textContent = value == null ? "" : String(value);
  if (cls) e.className = cls; return e;
}
function fillSelect(id, values) {
  for (const v of [...new Set(values)].sort()) $(id).append(new Option(v, v));
}
function visible() {
  const q = $("q").value.toLowerCase(), p = $("protocol").value, s = $("solver").value;
  const g = $("grade").value, hide = $("hide-synthetic").checked;
  return rows.filter(r => (!p || r.protocol === p) && (!s || r.solver === s)
    && (!g || r.grade === g) && !(hide && r.synthetic)
    && (!q || [r.solver, variantText(r.variant), campaignText(r), r.protocol]
      .join(" ").toLowerCase().includes(q)));
}
function render() {
  const shown = visible().sort((a, b) => {
    const x = cellValue(a, sortKey), y = cellValue(b, sortKey);
    return (x > y ? 1 : x < y ? -1 : 0) * sortDir;
  });
  const body = $("grades").tBodies[0]; body.replaceChildren();
  for (const r of shown) {
    const tr = document.createElement("tr"); tr.dataset.scoreId = r.score_id;
    tr.append(text("td", r.solver), text("td", variantText(r.variant)), text("td", r.protocol));
    const campaign = text("td", campaignText(r));
    if (r.synthetic) campaign.append(text("span", "SYNTHETIC", "syn"));
    const grade = document.createElement("td");
    const button = text("button", r.grade, "grade " + r.grade);
    button.addEventListener("click", () => openCell(r)); grade.append(button);
    tr.append(campaign, grade,
      text("td", r.max_abs_E_over_uval == null ? "" : r.max_abs_E_over_uval.toPrecision(3)),
      text("td", r.n_points), text("td", r.submitter));
    body.append(tr);
  }
  $("count").textContent = shown.length + " of " + rows.length + " grades";
  document.body.dataset.rows = shown.length;
  for (const th of document.querySelectorAll("th"))
    th.setAttribute("aria-sort", th.dataset.key === sortKey ? (sortDir > 0 ? "ascending"
      : "descending") : "none");
}
function openCell(r) {
  $("cell-title").textContent = r.solver + " " + variantText(r.variant) + " on "
    + campaignText(r) + (r.synthetic ? " [SYNTHETIC]" : "") + ": " + r.grade;
  const img = $("cell-figure"); delete img.dataset.loaded;
  img.onload = () => { img.dataset.loaded = img.naturalWidth + "x" + img.naturalHeight; };
  img.src = r.figure;
  const box = $("cell-diagnosis"); box.replaceChildren();
  if (r.diagnosis) {
    const frame = document.createElement("iframe"); frame.id = "diagnosis-frame";
    frame.src = r.diagnosis; box.append(frame);
  } else box.append(text("p", "no stored diagnosis of this campaign"));
  $("cell").dataset.scoreId = r.score_id; $("cell").showModal();
}
async function load() {
  const [grades, campaigns] = await Promise.all(
    ["/api/grades", "/api/campaigns"].map(u => fetch(u).then(r => r.json())));
  rows = grades;
  for (const c of campaigns.filter(c => c.synthetic))
    $("notices").append(text("div", "SYNTHETIC DATA: campaign C" + c.campaign_id + " '"
      + c.title + "' v" + c.version + " is synthetic (generated, not measured)",
      "notice synthetic"));
  fillSelect("protocol", rows.map(r => r.protocol)); fillSelect("solver", rows.map(r => r.solver));
  const url = new URLSearchParams(location.search);   // shareable views: ?protocol=...&open=ID
  for (const id of ["q", "protocol", "solver", "grade"]) if (url.has(id)) $(id).value = url.get(id);
  $("hide-synthetic").checked = url.get("synthetic") === "hide";
  if (url.has("sort")) { sortKey = url.get("sort").replace(/^-/, "");
    sortDir = url.get("sort").startsWith("-") ? -1 : 1; }
  render();
  const open = rows.find(r => String(r.score_id) === url.get("open"));
  if (open) openCell(open);
  document.body.dataset.state = "ready";
}
for (const id of ["q", "protocol", "solver", "grade", "hide-synthetic"])
  $(id).addEventListener("input", render);
for (const th of document.querySelectorAll("th")) th.addEventListener("click", () => {
  sortDir = th.dataset.key === sortKey ? -sortDir : 1; sortKey = th.dataset.key; render(); });
load().catch(e => { document.body.dataset.state = "error: " + e; });
</script></body></html>
"""
