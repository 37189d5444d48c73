"""MAVLink's position and velocity scalings have one home, ``sitl/units.py``: its rules are
checked against exact decimal arithmetic, and no other module of ``mavreact/`` or ``sitl/`` may
convert degrees and degE7 itself (a ``1e7`` / ``1e-7`` factor)."""
from __future__ import annotations

import ast
import math
import random
from decimal import Decimal
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sitl import units
from sitl.units import m_s_to_cm_s, m_s_to_cm_s_3
from sitl.wire import _i16, _i16_3

REPO = Path(__file__).resolve().parents[3]
HOME = "sitl/units.py"
FACTORS = (1e7, 1e-7)


def test_that_degrees_become_the_nearest_deg_e7():
    rng = random.Random(12)
    for _ in range(20_000):
        deg = rng.uniform(-180.0, 180.0)
        exact = Decimal(deg) * 10**7
        # PX4's mission code: round(lat * 1e7); truncation is up to one unit off
        assert abs(Decimal(units.deg_to_e7(deg)) - exact) <= Decimal("0.5000001"), deg
    assert units.deg_to_e7(47.397742) == 473977420 and units.deg_to_e7(-122.5439987) == -1225439987
    assert units.deg_to_e7(-0.00000009) == -1  # rounded, not truncated towards zero


def test_that_deg_e7_becomes_the_double_nearest_its_decimal_value():
    rng = random.Random(13)
    for _ in range(20_000):
        e7 = rng.randint(-1_800_000_000, 1_800_000_000)
        assert units.e7_to_deg(e7) == float(Decimal(e7) / 10**7), e7
    assert units.e7_to_deg(473977420) == 47.397742  # as the file text "47.397742" reads
    assert units.mm_to_m(488123) == 488.123 and units.cm_s_to_m_s(-157) == -1.57


def test_that_every_deg_e7_survives_the_round_trip():
    rng = random.Random(14)
    for _ in range(20_000):
        e7 = rng.randint(-1_800_000_000, 1_800_000_000)
        assert units.deg_to_e7(units.e7_to_deg(e7)) == e7
        mm = rng.randint(-10_000_000, 10_000_000)
        assert units.m_to_mm(units.mm_to_m(mm)) == mm


def test_that_absurd_values_saturate_instead_of_breaking_a_frame():
    assert units.deg_to_e7(1e10) == units.INT32_MAX and units.deg_to_e7(-1e10) == units.INT32_MIN
    assert units.deg_to_e7(math.nan) == 0 and units.m_to_mm(math.inf) == units.INT32_MAX
    assert units.m_s_to_cm_s(1e6) == units.INT16_MAX and units.m_s_to_cm_s(-1e6) == units.INT16_MIN


def test_that_the_mavproxy_rule_is_truncation():
    # pymavlink's mavwp: int(float(text) * 1e7)
    assert units.deg_to_e7_truncated(47.3977421) == int(47.3977421 * 10**7)
    assert units.deg_to_e7_truncated(-0.00000009) == 0


def _is_factor(node: ast.AST) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return any(node.value == f for f in FACTORS)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):  # 10**7, 10 ** -7
        try:
            return any(eval(compile(ast.Expression(node), "<factor>", "eval")) == f for f in FACTORS)  # noqa: S307
        except Exception:
            return False
    if isinstance(node, ast.UnaryOp):
        return _is_factor(node.operand)
    return False


def degree_conversions(source: str) -> list[str]:
    """Where ``source`` converts between degrees and degE7 itself."""
    tree = ast.parse(source)
    found = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Mult, ast.Div, ast.FloorDiv, ast.Mod)):
            if _is_factor(node.left) or _is_factor(node.right):
                found.append(f"line {line}: {ast.unparse(node)}")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "divmod":
            if any(_is_factor(a) for a in node.args):
                found.append(f"line {line}: {ast.unparse(node)}")
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            value = node.value
            if isinstance(value, ast.Constant) and isinstance(value.value, float) and _is_factor(value):
                found.append(f"line {line}: a degE7 factor named again ({ast.unparse(node)})")
    return found


def library_files() -> list[Path]:
    return sorted(p for root in ("mavreact", "sitl") for p in (REPO / root).rglob("*.py"))


def test_that_no_module_converts_degrees_outside_the_home():
    found = {}
    for path in library_files():
        rel = str(path.relative_to(REPO))
        if rel != HOME and (copies := degree_conversions(path.read_text(encoding="utf-8"))):
            found[rel] = copies
    assert not found, f"degree <-> degE7 conversions outside {HOME} (use sitl.units): {found}"


@pytest.mark.parametrize("source", [
    "x = lat * 1e7\n",
    "lat = msg.lat * 1e-7\n",
    "lat = item.x / 1e7\n",
    "lat = item.x / 10_000_000\n",
    "DEG_E7 = 1e7\n",
    "whole, frac = divmod(v, 10**7)\n",
    "x = int(round(lat * 1.0e7))\n",
])
def test_that_the_check_sees_a_conversion(source):
    assert degree_conversions(source)


@pytest.mark.parametrize("source", [
    "GPS_HEALTHY_US = 10_000_000\n",
    "y = np.maximum(err, 1e-7)\n",
    "spec = ParamSpec('MIX_CT', 1e-6, 1e-7, 1e-2)\n",
    "x = units.deg_to_e7(lat)\n",
])
def test_that_the_check_leaves_other_numbers_alone(source):
    assert not degree_conversions(source)


EDGES = (0.0, -0.0, 0.5, -0.5, 1.5, 2.5, -2.5, 327.665, 327.675, -327.685, 327.67, -327.68, 1e300, -1e300,
         float("inf"), float("-inf"), float("nan"), 5e-324,
         214.7483647, 214.74836475, -214.7483648, -214.74836485, 2147483.647, 2147483.6475, -2147483.6485)


@given(st.lists(st.one_of(st.sampled_from(EDGES), st.floats(allow_nan=True, allow_infinity=True)), min_size=3, max_size=3))
def test_that_the_three_component_scalings_are_the_single_ones(v):
    """``m_s_to_cm_s_3``, ``geodetic_to_e7_e7_mm`` and ``wire._i16_3`` (the hot loop's) give what
    the one-value functions give, at the rounding ties, the saturation limits, infinities and NaN."""
    assert m_s_to_cm_s_3(v) == tuple(m_s_to_cm_s(x) for x in v)
    assert _i16_3(*v) == tuple(_i16(x) for x in v)
    geo = units.geodetic_to_e7_e7_mm(*v)
    assert geo == (units.deg_to_e7(v[0]), units.deg_to_e7(v[1]), units.m_to_mm(v[2]))
    for got in (*m_s_to_cm_s_3(v), *_i16_3(*v), *geo):
        assert type(got) is int
