"""The env computes what the recording holds (tests/primer_env/env_recording.py): observations,
rewards, terminations, infos and metrics over 200 steps at 1, 3, 8 and 32 drones, within 1e-9."""

import numpy as np
import pytest
from env_recording import FULL_UP_TO, PATH, SIZES, record

ATOL = 1e-9


@pytest.mark.parametrize("num_drones", SIZES)
def test_the_env_computes_what_was_recorded(num_drones):
    with np.load(PATH) as data:
        expected = {k.split("/", 1)[1]: data[k] for k in data.files if k.startswith(f"{num_drones}/")}
    got = record(num_drones)
    assert list(got["metric_names"]) == list(expected["metric_names"])
    for key in ("rewards", "done", "infos", "metrics"):
        np.testing.assert_allclose(got[key], expected[key], rtol=0, atol=ATOL, err_msg=key)
    if num_drones <= FULL_UP_TO:
        np.testing.assert_allclose(got["obs"], expected["obs"], rtol=0, atol=ATOL, err_msg="observations")
        return
    # A fingerprint sums many entries: its tolerance is 1e-14 per entry (reordered float64 sums
    # differ by about 1e-16) times their count, 3.8e-10 at 32 drones. One entry changed by 1e-9
    # moves some of the 16 projections past it unless all 16 of its weights lie below 0.38 in
    # magnitude (a chance of 0.38**16 = 2e-7).
    sizes = expected["obs"][:, :1]
    np.testing.assert_array_equal(got["obs"][:, 0], expected["obs"][:, 0], err_msg="observation sizes")
    off = np.abs(got["obs"] - expected["obs"]) > 1e-14 * sizes
    assert not off.any(), f"observations differ from step {int(np.argmax(off.any(axis=1)))} on"
