"""The shipped dam break (cases/dambreak_2d.toml) at coarse resolution (dr = 0.1 m) to
0.7 s, until the front reaches the right wall: the surge front against Koshizuka & Oka's
(1996) MPS computation and experiment, and the figure of the run."""

import pytest

from poresph.case import load_case
from poresph.runner import run_case

pytestmark = pytest.mark.slow  # a coarse physics run of a shipped case: make test-fast skips it

COARSE = ["domain.particle_spacing=0.1", "time.end=0.7", "output.checkpoint_interval=0"]


def test_coarse_dam_break_front_follows_koshizuka_and_oka(tmp_path):
    m = run_case(load_case("cases/dambreak_2d.toml", COARSE), tmp_path, quiet=True)
    assert m["stopped"] is None and m["particles_out"] == 0
    front = m["dam_break_front"]
    assert front["points_compared"] == 9
    # measured at dr = 0.1 m: 0.042 from the MPS computation, 0.26 from the experiment,
    # whose front is slower (0.018 and 0.27 at the shipped dr = 0.03 m, docs/validation.md)
    assert front["front_error_vs_computed_mean"] < 0.2
    assert front["front_error_mean"] < 0.35
    assert front["front_at_wall_t"] == pytest.approx(0.7, abs=0.1)
    assert (tmp_path / "plots" / "dam_break_front.png").is_file()
