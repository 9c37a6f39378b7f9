"""Fixtures of the hard cases; the invariants and bounds are in :mod:`stability_invariants`."""

import pytest
from stability_invariants import INTEGRATORS


def pytest_generate_tests(metafunc):
    """Run every test that takes ``integrator`` once per time integrator.

    A case an integrator cannot pass is marked by its module's ``INTEGRATOR_XFAIL``, a dict
    ``{(test name, integrator): reason}`` (the test name as pytest shows it without the
    integrator, e.g. ``"test_lava_pours_over_a_cliff[ci]"``): a strict xfail that only an
    AssertionError (a bound or a case check) satisfies.
    """
    if "integrator" in metafunc.fixturenames:
        metafunc.parametrize("integrator", INTEGRATORS)


def pytest_collection_modifyitems(items):
    for item in items:
        callspec = getattr(item, "callspec", None)
        if callspec is None or "integrator" not in callspec.params:
            continue
        table = getattr(item.module, "INTEGRATOR_XFAIL", {})
        integrator = callspec.params["integrator"]
        others = "-".join(
            i for i in callspec.id.split("-") if i != integrator
        )  # the id without the integrator's part
        name = f"{item.originalname}[{others}]" if others else item.originalname
        reason = table.get((name, integrator))
        if reason is not None:
            item.add_marker(pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason))


@pytest.fixture
def report(request):
    """Print a case's measured numbers (shown with ``pytest -s``, and with a failure's output)."""

    def say(text):
        print(f"\n[{request.node.name}] {text}")

    return say
