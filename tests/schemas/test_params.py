"""The one wording of argument errors (schemas/kit/params.py) and every constraint declared with it.

Like scikit-learn's test of its declared parameter constraints: every module of the project that
declares a :class:`Param` is imported, and each declaration is fed a value its constraint refuses;
the message must name the argument, the function, the rule and the value, and end with the fix.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from schemas.kit.params import EndsWith, Interval, Matches, Near, OneOf, Param, SomeOf, declared, must_be

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("generator", "hint_data", "hint_eval", "baselines", "schemas")


class Refused(Exception):
    """Stands in for the package's own error class."""


def _declaring_modules() -> list[str]:
    """Every project module whose source declares a Param (found by reading, so new ones join by themselves)."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            own = path.name == "params.py" and path.parent.name == "kit"
            if not own and "Param(" in path.read_text(encoding="utf-8"):
                found.append(".".join(path.relative_to(ROOT).with_suffix("").parts))
    return found


def _declarations() -> list[tuple[str, Param]]:
    """``(module.NAME, param)`` for every Param assigned at module level (dicts of them included), where assigned."""
    out = []
    for name in _declaring_modules():
        module = importlib.import_module(name)
        source = Path(module.__file__).read_text(encoding="utf-8")
        for attr, value in vars(module).items():
            if not re.search(rf"^{re.escape(attr)}\s*(:[^=\n]*)?=", source, re.MULTILINE):
                continue  # imported from the module that declares it
            values = value.items() if isinstance(value, dict) else [(None, value)]
            out += [(f"{name}.{attr}" + (f"[{key!r}]" if isinstance(value, dict) else ""), v)
                    for key, v in values if isinstance(v, Param)]
    return out


DECLARED = _declarations()
_OWN = [  # this test's own declarations (made after the project's were collected)
    Param("n", Interval(int, 1, 3), fix="Pass 1, 2 or 3.", caller="f"),
    Param("share", Interval(float, 0, 1), fix="A share.", caller="f", optional=True),
]


def test_every_declared_param_is_bound_in_its_module():
    bound = [id(p) for _, p in DECLARED]
    project = [p for p in declared() if id(p) not in {id(q) for q in _OWN}]
    assert len(bound) == len(set(bound)) >= 30, "each declaration is listed once, in its own module"
    assert [p for p in project if id(p) not in bound] == [], "declare constraints as module-level data"


@pytest.mark.parametrize("param", [p for _, p in DECLARED], ids=[i for i, _ in DECLARED])
def test_each_declared_constraint_refuses_a_bad_value_with_the_house_message(param):
    bad = param.constraint.refused
    assert not param.constraint.accepts(bad)
    caller = param.caller or "some_function"
    with pytest.raises(Refused) as err:
        param.check(bad, Refused, caller=None if param.caller else caller)
    text = str(err.value)
    assert text.startswith(f"The {param.name!r} parameter of {caller} must be {param.expected()}. ")
    assert f"Got {bad!r} instead." in text
    assert param.fix and text.endswith(param.fix), "every declaration says how to fix a bad value"
    assert "\n" not in text



def test_the_wording_is_scikit_learns_with_the_fix():
    assert must_be("workers", "build_release", "an integer >= 1", 0, "Leave it out.") == (
        "The 'workers' parameter of build_release must be an integer >= 1. Got 0 instead. Leave it out.")
    assert must_be("x", "f", "a number", "y") == "The 'x' parameter of f must be a number. Got 'y' instead."
    long = must_be("x", "f", "short", "z" * 500)
    assert len(long) < 250 and long.endswith("... instead.")


def test_constraints_say_what_they_admit_and_normalize():
    n, share = _OWN
    assert n.check(2, Refused) == 2 and share.check(None, Refused) is None and share.check(1, Refused) == 1.0
    for bad in (0, 4, 2.0, True, "2"):
        with pytest.raises(Refused, match=r"must be an integer in \[1, 3\]\."):
            n.check(bad, Refused)
    assert Near((0.0, 0.05, 0.1)).normalize(0.05000000001) == 0.05 and not Near((0.0,)).accepts(float("nan"))
    assert str(OneOf(("a", "b"))) == "one of 'a', 'b'" and OneOf(("a",)).hint("aa") == " Did you mean 'a'?"
    assert SomeOf(("cpu", "gpu")).normalize(("cpu",)) == ["cpu"] and not SomeOf(("cpu",)).accepts("cpu")
    assert EndsWith((".csv.gz",)).accepts(Path("x.CSV.GZ")) and not EndsWith((".png",)).accepts(3)
    assert Matches(r"[a-z]+", "letters").accepts("abc") and not Matches(r"[a-z]+", "letters").accepts("abc1")
    assert str(Interval(float, 0.5)) == "a number >= 0.5" and str(Interval(int, 0, 4294967295)).endswith("4294967295]")
