"""The bore's cropped collision mesh in episodes: the same outcomes, the whole mesh near its
edge."""

import dataclasses

import pytest

from pih_drake.params import ActionParams

pytestmark = pytest.mark.drake


@pytest.fixture(scope="module")
def runners():
    from pih_drake.sim.runner import EpisodeRunner, load_sim_settings

    st = load_sim_settings()
    assert st.collision_crop  # the default collides through the cropped mesh
    return EpisodeRunner(settings=st), EpisodeRunner(
        settings=dataclasses.replace(st, collision_crop=False)
    )


def test_a_tilted_insertion_on_the_cropped_mesh_has_the_whole_mesh_outcome(runners):
    crop, whole = runners
    p = ActionParams(-0.5882352941176472, 28.636363636363637, 0.0)
    a, b = crop.run(p, 3), whole.run(p, 3)
    assert a.success and b.success and a.reason == b.reason == "inserted"
    assert a.decided_by == b.decided_by == "deep_calm"
    # the same contact polygons in another order: the same forces to rounding
    assert a.peak_force_N == pytest.approx(b.peak_force_N, rel=1e-6)
    assert a.sim_time_s == pytest.approx(b.sim_time_s, abs=1e-9)
    assert (False, False) not in crop._more_rigs  # never near the crop's edge


def test_a_pipe_nearing_the_fittings_edge_is_simulated_on_the_whole_mesh(runners):
    crop, whole = runners
    # 5 mm off the axis, tilted 30 deg: the rotation presses the pipe 10 mm off the axis,
    # its rim past the outer hexagon's flat (15 mm)
    p = ActionParams(5.0, 30.0, 0.0)
    a, b = crop.run(p, 1), whole.run(p, 1)
    assert (False, False) in crop._more_rigs
    assert a.outcome_key() == b.outcome_key()  # bit-identical: the whole mesh's episode
