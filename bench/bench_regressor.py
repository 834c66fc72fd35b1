"""Cost of the dynamics regressor and of the base parameters (`pdcodegen.model.regressor`).

Per robot spec (default: every spec in derive/ and derive/ur5e.urdf):
- building the CasADi regressor Y(q, dq, dq_r, ddq_r) and its operation count (CSE);
- evaluating it at 1000 states through CasADi's `map` (the SX virtual machine, not compiled C),
  beside Pinocchio's `computeJointTorqueRegressor` on the same states (Python loop, the model of
  tests/pinocchio_models.py; planar and DH specs only);
- the base parameters: `base_parameters` with its exact route (rational row reduction of the
  exact regressor, plus the sampled QR it is checked with; "-" when the chain's kinematics are
  not rational) and with the sampled route alone, with the rank each found.

python bench/bench_regressor.py [SPEC ...]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

STATES = 1000


def _seconds(work) -> tuple[float, object]:
    start = time.perf_counter()
    out = work()
    return time.perf_counter() - start, out


def bench(path: Path) -> str:
    from pdcodegen.model import build_chain
    from pdcodegen.model import regressor as rg
    from pdcodegen.spec import load_spec

    spec = load_spec(path)
    chain = build_chain(spec)
    build, function = _seconds(lambda: rg.regressor_function(chain))
    states = rg.seeded_states(chain, STATES, seed=0)
    evaluate, _ = _seconds(lambda: rg.evaluate(function, states))
    pinocchio = "-"
    if spec.kinematics in ("planar", "dh"):
        import pinocchio as pin
        from pinocchio_models import pinocchio_model

        model = pinocchio_model(spec)
        data = model.createData()

        def loop():
            for q, v, a in zip(states["q"], states["dq"], states["ddq_r"], strict=True):
                pin.computeJointTorqueRegressor(model, data, q, v, a)

        pinocchio = f"{1e6 * _seconds(loop)[0] / STATES:8.1f}"
    exact, proven = _seconds(lambda: rg.base_parameters(chain))
    exact_text, rank_exact = ("-", "-") if not proven.exact else (f"{exact:6.2f}", str(proven.rank))
    sampled, base = _seconds(lambda: rg.base_parameters(chain, exact=False))
    return (
        f"{chain.name:14s} {chain.ndof:2d} {rg.layout(chain).size:4d} {build:6.2f} "
        f"{function.n_instructions():7d} {1e6 * evaluate / STATES:8.1f} {pinocchio:>8s} "
        f"{exact_text:>6s} {rank_exact:>4s} {sampled:6.2f} {base.rank:4d}"
    )


def main(argv: list[str]) -> int:
    shipped = [*sorted((ROOT / "derive").glob("*.yaml")), ROOT / "derive" / "ur5e.urdf"]
    paths = [Path(a) for a in argv] or shipped
    print("robot           n    p  build  instrs  us/state  pin us  exact  rank  sampled rank")
    for path in paths:
        print(bench(path), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
