"""pdcodegen: proven, generated PD+ trajectory-tracking controller code for robot manipulators."""

__version__ = "0.1.0"
