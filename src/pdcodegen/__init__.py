"""pdcodegen: proven, generated PD+ trajectory-tracking controller code for robot manipulators.

The Python API (docs/python-api.md): the functions the command line runs, one per stage, under
short names. They load on first use, so `import pdcodegen` (and the CLI) starts fast:

    load_spec, parse_spec   spec (YAML) -> RobotSpec               pdcodegen.spec
    build_model             RobotSpec -> RobotModel                pdcodegen.model
    mass_matrix, coriolis_matrix, gravity_vector
                            M(q), C(q, dq), G(q) as SymPy in sin(q_i), cos(q_i)
    build_control_laws      RobotModel -> ControlLaws              pdcodegen.control.laws
    run_proofs              ControlLaws -> ProofReport             pdcodegen.prove.obligations
    emit_code               ControlLaws -> {file name: text}       pdcodegen.emit
    simulate_closed_loop    ControlLaws -> SimulationResult        pdcodegen.simulate.closed_loop
    scenario_figures        SimulationResult -> {figure: PNG}      pdcodegen.simulate.plots
    derive_controller       spec path -> DeriveResult (all of `pdcodegen derive`)
    Cache                   the cache of `simulate` and `report`   pdcodegen.simulate.cache

(`prove` and `simulate` are this package's subpackages, hence `run_proofs` and
`simulate_closed_loop` for their main functions; both names are the same objects.)
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# name -> (module, attribute): imported on first access (PEP 562)
_LAZY = {
    "load_spec": ("pdcodegen.spec", "load_spec"),
    "parse_spec": ("pdcodegen.spec", "parse_spec"),
    "RobotSpec": ("pdcodegen.spec", "RobotSpec"),
    "build_model": ("pdcodegen.model", "build_model"),
    "RobotModel": ("pdcodegen.model", "RobotModel"),
    "Dynamics": ("pdcodegen.model", "Dynamics"),
    "build_control_laws": ("pdcodegen.control.laws", "build_control_laws"),
    "ControlLaws": ("pdcodegen.control.laws", "ControlLaws"),
    "run_proofs": ("pdcodegen.prove.obligations", "prove"),
    "ProofReport": ("pdcodegen.prove.obligations", "ProofReport"),
    "emit_code": ("pdcodegen.emit", "emit_code"),
    "simulate_closed_loop": ("pdcodegen.simulate.closed_loop", "simulate"),
    "SimulationResult": ("pdcodegen.simulate.closed_loop", "SimulationResult"),
    "scenario_figures": ("pdcodegen.simulate.plots", "scenario_figures"),
    "derive_controller": ("pdcodegen.pipeline", "derive_controller"),
    "Cache": ("pdcodegen.simulate.cache", "Cache"),
}

__all__ = [
    "__version__",
    *sorted(_LAZY),
    "coriolis_matrix",
    "gravity_vector",
    "mass_matrix",
]


def __getattr__(name: str):
    if name in _LAZY:
        module, attribute = _LAZY[name]
        value = getattr(importlib.import_module(module), attribute)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'pdcodegen' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


def _closed_form(robot):
    """The closed form of a RobotSpec, RobotModel, ControlLaws or Dynamics."""
    from .model import Dynamics, RobotModel, build_model
    from .spec import RobotSpec

    if isinstance(robot, Dynamics):
        return robot
    if isinstance(robot, RobotSpec):
        robot = build_model(robot)
    if not isinstance(robot, RobotModel):
        robot = getattr(robot, "model", None)  # ControlLaws
        if not isinstance(robot, RobotModel):
            raise TypeError("expected a RobotSpec, RobotModel, ControlLaws or Dynamics")
    return robot.closed_form()


def mass_matrix(robot):
    """M(q) of eq. (1), exact, as a SymPy Matrix in sin(q_i), cos(q_i) (and q_i of prismatic
    joints). `robot`: a RobotSpec, RobotModel, ControlLaws or Dynamics. Raises
    `pdcodegen.model.SizeBudgetExceeded` where the closed form outgrows its term budget."""
    dynamics = _closed_form(robot)
    return dynamics.in_q(dynamics.mass_matrix)


def coriolis_matrix(robot):
    """C(q, dq) of eq. (2)-(3) (Christoffel symbols) in sin(q_i), cos(q_i) and dq_i."""
    dynamics = _closed_form(robot)
    return dynamics.in_q(dynamics.coriolis_matrix)


def gravity_vector(robot):
    """G(q) = dP/dq in sin(q_i), cos(q_i)."""
    dynamics = _closed_form(robot)
    return dynamics.in_q(dynamics.gravity_vector)
