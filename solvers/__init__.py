"""Built-in simulators of physval, registered through the ``physval.solvers`` entry-point group.

This package imports :mod:`physval_data`; :mod:`physval_data` never imports it.
"""
