"""Every family of compiled kernels has the same on/off switch (physval_data._numba.KernelSwitch):
``set_enabled`` returns the previous setting and ``enabled`` is on only where numba is
importable. One test over the families instead of a copy in each kernel test."""

from __future__ import annotations

import importlib

import pytest

KERNEL_MODULES = ("solvers.discrete_shell._kernels", "solvers.koiter_shell._kernels",
                  "solvers._der_kernels", "solvers._friction_kernels", "solvers._pd_plate_kernels",
                  "solvers._pd_rod_kernels",
                  "physval_data.reference._rod3d_kernels",
                  "physval_data.protocols.stick_slip._collocation_kernels")


@pytest.mark.parametrize("module_name", KERNEL_MODULES)
def test_set_enabled_returns_the_previous_setting(module_name):
    kernels = importlib.import_module(module_name)
    previous = kernels.set_enabled(False)
    try:
        assert kernels.enabled() is False
        assert kernels.set_enabled(True) is False
        assert kernels.enabled() is kernels.AVAILABLE
    finally:
        kernels.set_enabled(previous)
