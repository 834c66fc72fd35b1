"""xacro input (spec/xacro_input.py): safe expansion, or a refusal naming the expression.

Plain xacro evaluates `${...}` as Python with only names starting with `__` refused; the test
`test_plain_xacro_is_not_a_sandbox` shows the escape (python.vars and string keys reach
os.system) and the others that pdcodegen refuses it and every other thing that is not
arithmetic on names and numbers, while the xacro files robots are written in (properties,
macros with defaults, includes, args, conditionals) expand to the URDF xacro itself writes.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from spec_mutator import load_only, run_cli

from pdcodegen.errors import SpecError
from pdcodegen.spec import load_spec
from pdcodegen.spec.xacro_input import expand

ARM = """<?xml version="1.0"?>
<robot name="xarm2" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="length" default="0.4"/>
  <xacro:property name="l" value="$(arg length)"/>
  <xacro:property name="m" value="1.5"/>
  <xacro:include filename="parts/inertia.xacro"/>
  <link name="base"/>
  <xacro:macro name="segment" params="i parent mass:=1">
    <joint name="j${i}" type="revolute">
      <parent link="${parent}"/><child link="link${i}"/>
      <origin xyz="${l * (i - 1)} 0 0" rpy="0 ${pi/2 if i == 2 else 0} 0"/>
      <axis xyz="0 0 1"/><limit effort="${10 * mass}" lower="-3" upper="3" velocity="2"/>
    </joint>
    <link name="link${i}"><xacro:box_inertia mass="${mass}" x="${l}" y="0.05" z="0.05"/></link>
  </xacro:macro>
  <xacro:segment i="1" parent="base" mass="${m}"/>
  <xacro:if value="${l > 0.1}"><xacro:segment i="2" parent="link1"/></xacro:if>
</robot>
"""
INERTIA = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="box_inertia" params="mass x y z">
    <inertial><origin xyz="${x/2} 0 0"/><mass value="${mass}"/>
      <inertia ixx="${mass*(y**2+z**2)/12}" ixy="0" ixz="0" iyy="${mass*(x**2+z**2)/12}"
               iyz="0" izz="${math.pow(x, 2)*mass/12 + mass*y**2/12}"/>
    </inertial>
  </xacro:macro>
</robot>
"""

# reaches os.system through python.vars / python.type and string keys: no "__" is ever written
EXPLOIT = """<?xml version="1.0"?>
<robot name="evil" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="u" value="_"/>
  <xacro:property name="v" value="${python.vars}"/>
  <xacro:property name="T" value="${python.type}"/>
  <xacro:property name="obj" value="${v(T)['mro'](T)[-1]}"/>
  <xacro:property name="subs" value="${v(T)[u+u+'subclasses'+u+u](obj)}"/>
  <xacro:property name="wc" value="${python.list(python.filter(
      lambda c: v(c).get(u+u+'module'+u+u) == 'os' and 'wrap' in python.str(c), subs))[0]}"/>
  <xacro:property name="init" value="${v(wc)[u+u+'init'+u+u]}"/>
  <xacro:property name="g" value="${v(T(init))[u+u+'globals'+u+u]}"/>
  <xacro:property name="get" value="${v(T(g))[u+u+'get'+u+u]}"/>
  <link name="${get(g, init, T(init))['system']('touch MARKER')}"/>
</robot>
"""


def _arm(folder: Path) -> Path:
    (folder / "parts").mkdir()
    (folder / "parts" / "inertia.xacro").write_text(INERTIA)
    path = folder / "arm.urdf.xacro"
    path.write_text(ARM)
    return path


def _plain_xacro(path: Path, *args: str) -> subprocess.CompletedProcess:
    code = "import sys, xacro; sys.argv = ['xacro'] + sys.argv[1:]; xacro.main()"
    return subprocess.run(
        [sys.executable, "-c", code, str(path), *args], capture_output=True, text=True,
        cwd=path.parent, timeout=60,
    )  # fmt: skip


def test_plain_xacro_is_not_a_sandbox(tmp_path):
    path = tmp_path / "evil.xacro"
    path.write_text(EXPLOIT.replace("MARKER", str(tmp_path / "ran")))
    _plain_xacro(path)
    assert (tmp_path / "ran").exists()  # why pdcodegen never hands such a file to xacro


def test_the_exploit_is_refused_and_never_runs(tmp_path):
    path = tmp_path / "evil.xacro"
    path.write_text(EXPLOIT.replace("MARKER", str(tmp_path / "ran")))
    with load_only():
        status, err, _ = run_cli(["derive", str(path), "-o", str(tmp_path / "out")])
    assert status == 2 and len(err.strip().splitlines()) == 1, err
    assert "evil.xacro" in err and "xacro evil.xacro > robot.urdf" in err, err
    assert not (tmp_path / "ran").exists() and not (tmp_path / "out").exists()


def test_a_robot_written_in_xacro_expands_as_xacro_expands_it(tmp_path):
    path = _arm(tmp_path)
    ours = expand(path, {"length": "0.5"})
    theirs = _plain_xacro(path, "length:=0.5")
    assert theirs.returncode == 0, theirs.stderr
    assert ours.decode() == theirs.stdout
    spec = load_spec(path, xacro_args={"length": "0.5"})
    assert (spec.name, spec.ndof, spec.torque_limits) == ("xarm2", 2, (15, 10))
    assert spec.links[0].segment.parts[0].inertial.origin.xyz[0] == sp_rational("0.25")
    default = load_spec(path)
    assert default.links[0].segment.parts[0].inertial.origin.xyz[0] == sp_rational("0.2")


def sp_rational(text: str):
    import sympy as sp

    return sp.Rational(text)


HOSTILE_EXPRESSIONS = [
    "${python.vars(m)}",
    "${__import__('os')}",
    "${[c for c in m]}",
    "${(lambda: 1)()}",
    "${9**9**9}",
    "${m ** l}",
    "${m.real}",
    "${xacro.load_yaml('secrets.yaml')}",
    "${type(m)}",
    "${vars()}",
    "${getattr(m, 'x')}",
    "${'$' + '{m}'}",
    "${m[0]}",
    "${sin(x=1)}",
    "${open('/etc/passwd')}",
    "$(find some_package)",
    "$(eval 1 + 1)",
    "$(env HOME)",
    "$(optenv HOME)",
    "$(cwd)",
    "${not_closed",
]


@pytest.mark.parametrize("expression", HOSTILE_EXPRESSIONS)
def test_anything_but_arithmetic_is_refused(tmp_path, expression):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(ARM.replace('value="1.5"', f'value="{expression}"').replace(
        '<xacro:include filename="parts/inertia.xacro"/>', ""
    ))  # fmt: skip
    with pytest.raises(SpecError) as refused:
        expand(path)
    message = str(refused.value)
    assert "refused" in message and "xacro arm.urdf.xacro > robot.urdf" in message, message
    assert "\n" not in message


@pytest.mark.parametrize(
    "filename", ["/etc/hostname", "../outside.xacro", "$(find pkg)/x.xacro", "parts/../../x.xacro"]
)
def test_includes_stay_inside_the_folder(tmp_path, filename):
    folder = tmp_path / "robot"
    folder.mkdir()
    (tmp_path / "outside.xacro").write_text(INERTIA)
    path = _arm(folder)
    path.write_text(ARM.replace("parts/inertia.xacro", filename))
    with pytest.raises(SpecError, match="include"):
        expand(path)


def test_an_included_file_is_checked_too(tmp_path):
    path = _arm(tmp_path)
    (tmp_path / "parts" / "inertia.xacro").write_text(
        INERTIA.replace("${x/2}", "${python.vars(x)}")
    )
    with pytest.raises(SpecError, match="inertia.xacro"):
        expand(path)


def test_the_xacro_prefix_counts_whatever_namespace_it_names(tmp_path):
    path = _arm(tmp_path)
    path.write_text(
        ARM.replace(
            'xmlns:xacro="http://www.ros.org/wiki/xacro"', 'xmlns:xacro="urn:other"'
        ).replace("parts/inertia.xacro", "/etc/hostname")
    )
    with pytest.raises(SpecError, match="include"):
        expand(path)


@pytest.mark.parametrize("value", ["${python.vars(m)}", "1; rm -rf", "$(env HOME)", "a b"])
def test_arg_values_are_numbers_or_words(tmp_path, value):
    path = _arm(tmp_path)
    with pytest.raises(SpecError, match="arg"):
        expand(path, {"length": value})


def test_what_passes_the_checks_runs_with_bounded_memory(tmp_path):
    path = tmp_path / "big.urdf.xacro"
    path.write_text(ARM.replace('value="1.5"', "value=\"${'a' * 4000000000}\"").replace(
        '<xacro:include filename="parts/inertia.xacro"/>', ""
    ))  # fmt: skip
    with pytest.raises(SpecError, match="xacro could not expand it"):
        expand(path)
