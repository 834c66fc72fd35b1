"""The spec's own rules for names: what a robot's or a parameter's name may be.

The name patterns, and the derivation's per-joint SymPy symbols a parameter may not take. What
a name may not be in the generated C and Python (keywords, macros, built-ins, modules, the
generated functions' arguments) is the output languages' business: `pdcodegen.identifiers`.
"""

from __future__ import annotations

import re

# names become C and Python identifiers and file names: matched whole (re.fullmatch, so a
# trailing newline is no match), and short enough for any file system
MAX_NAME = 64
ROBOT_NAME = re.compile(r"[a-z][a-z0-9_]*")
PARAMETER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")

# The derivation's SymPy symbols, one per joint: q1, dq1, s1 = sin q1, c1 = cos q1 and the laws'
# q_d1, kp1, lambda1, ... A parameter of such a name would be that symbol (SymPy symbols are
# equal by name and assumptions) and silently merge with it; `control.laws` names its symbols
# from this list.
JOINT_SYMBOL_PREFIXES = (
    "q", "dq", "s", "c", "q_d", "dq_d", "ddq_d", "kp", "kv", "alpha", "beta", "lambda", "kd",
)  # fmt: skip
JOINT_SYMBOL = re.compile(rf"({'|'.join(JOINT_SYMBOL_PREFIXES)})[0-9]+")
