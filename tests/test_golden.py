"""Every shipped path gives bitwise the results recorded in golden_hashes.json.

A change that alters results on purpose regenerates the file (``python tests/golden.py
--write``) and says why in its commit message; see tests/golden.py.
"""

import json

import golden
import pytest

RECORDED = json.loads(golden.HASHES.read_text())


def test_fingerprints_were_recorded_with_the_installed_versions():
    """Bits depend on MuJoCo's (and numpy's, SciPy's, numba's) release: the fingerprints
    speak of the versions they were recorded with, which pyproject.toml pins."""
    def minor(versions):
        return {name: ".".join(v.split(".")[:2]) for name, v in versions.items()}

    recorded = RECORDED.get(golden.ENVIRONMENT_KEY, {})
    assert minor(recorded) == minor(golden.environment()), (
        f"fingerprints recorded with {recorded}, installed {golden.environment()}: install "
        "the pinned versions or regenerate (python tests/golden.py --write) and say why")


def _same_machine_class():
    """Bits are comparable only on the machine class (and pins) they were recorded on."""
    recorded = RECORDED.get(golden.INSTRUCTION_SET_KEY)
    if recorded != golden.instruction_set():
        pytest.skip(f"fingerprints recorded on {recorded}, this machine is "
                    f"{golden.instruction_set()}: its bits differ (tests/golden.py)")


@pytest.mark.parametrize("case", sorted(golden.CASES))
def test_results_are_bitwise_unchanged(case):
    _same_machine_class()
    assert case in RECORDED, f"no recorded fingerprint for {case}: run tests/golden.py --write"
    got = golden.CASES[case]()
    changed = sorted(k for k in set(got) | set(RECORDED[case])
                     if got.get(k) != RECORDED[case].get(k))
    assert not changed, (f"{case}: these results changed: {changed} (recorded with "
                         f"{RECORDED.get(golden.ENVIRONMENT_KEY)}, running {golden.environment()})")
