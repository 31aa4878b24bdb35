"""The functions issue 13 names exist, with type hints on every parameter and the return,
and docstrings that state the units of what they take and give."""

import inspect

import pytest

import haff

# function -> unit strings its docstring must state
UNITS = {
    "gamma_tilde": ["d^2", "n d^2 sqrt(T/m)"],
    "d_rr": ["d^2"],
    "d_rs": ["d^2"],
    "gamma_o": ["d^2"],
    "hcs": ["dimensionless", "n d^2 sqrt(T/m)", "d^2"],
    "evolve": ["d sqrt(m/T0)", "T0", "d^-3", "d^2"],
    "read_run": ["d sqrt(m/T0)", "T0", "units"],
    "read_table": ["units"],
    "run_dem": ["d sqrt(m/T0)", "T/T(0)", "d"],
}


@pytest.mark.parametrize("name", sorted(UNITS))
def test_function_has_hints_and_a_docstring_with_units(name):
    f = getattr(haff, name)
    assert name in haff.__all__
    sig = inspect.signature(f)
    for p in sig.parameters.values():
        assert p.annotation is not inspect.Parameter.empty, f"{name}: parameter {p.name} has no type hint"
    assert sig.return_annotation is not inspect.Signature.empty, f"{name}: no return type hint"
    doc = inspect.getdoc(f) or ""
    for unit in UNITS[name]:
        assert unit in doc, f"{name}: the docstring does not state the unit {unit!r}"


def test_every_public_name_is_documented():
    for name in haff.__all__:
        obj = getattr(haff, name)
        if callable(obj):
            assert inspect.getdoc(obj), name


def test_argument_error_is_a_value_error():
    assert issubclass(haff.ArgumentError, ValueError)
