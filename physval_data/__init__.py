"""physval: physical validation of simulators of slender elastic structures and frictional
contact."""

__version__ = "0.1.0"
