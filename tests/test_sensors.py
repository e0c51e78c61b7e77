"""The sensor model's timing and errors (`gaplan_mj.sim.sensors`), against hand-counted
firing orders and the error model's own statistics."""

import math

import numpy as np
import pytest

from conftest import SCENARIOS
from gaplan_mj.config import load_scenario
from gaplan_mj.config_world import SensorsConfig
from gaplan_mj.exceptions import ConfigError
from gaplan_mj.sim.sensors import SONAR_PERIOD_S, SonarModel

MOUNTS = np.array([[0.07, 0.10, math.pi / 2], [0.125, 0.075, 0.72], [0.144, 0.03, 0.26], [0.144, -0.03, -0.26],
                   [0.12, -0.075, -0.72], [0.07, -0.10, -math.pi / 2], [-0.146, -0.058, -2.53], [-0.146, 0.058, 2.53]])
QUIET = dict(sonar_noise_m=0.0, sonar_noise_per_m=0.0, sonar_dropout=0.0, specular_from_deg=90.0, specular_full_deg=90.0)


def fired_order(cfg: SensorsConfig, n_ticks: int, tick_s: float) -> list[list[int]]:
    """Which transducers report at each of ``n_ticks`` ticks ``tick_s`` apart."""
    model = SonarModel(cfg, MOUNTS, np.zeros((0, 4)), 5.0, np.random.default_rng(0))
    raw = np.arange(1, 9) * 0.5  # every transducer "sees" something, at a range of its own
    out = []
    for k in range(n_ticks):
        r = model.read(k * tick_s, raw, (0.0, 0.0, 0.0))
        out.append(np.flatnonzero(np.isfinite(r)).tolist())
        np.testing.assert_allclose(r[np.isfinite(r)], raw[np.isfinite(r)])  # quiet: exact
    return out


def test_default_fires_one_at_a_time_in_order():
    # ARCOS's legacy cycle: transducer k at k * 40 ms, each again 320 ms later
    got = fired_order(SensorsConfig(**QUIET), 16, SONAR_PERIOD_S)
    assert got == [[k % 8] for k in range(16)]


def test_ticks_between_firings_report_nothing_new():
    # a 20 ms sensor tick sees a firing every other tick
    got = fired_order(SensorsConfig(**QUIET), 8, SONAR_PERIOD_S / 2)
    assert got == [[0], [], [1], [], [2], [], [3], []]


def test_polling_sequence_repeats_and_leaves_out():
    # ARCOS's POLLING: the front pair twice per cycle; 0 and 5-7 never fire
    got = fired_order(SensorsConfig(polling=[2, 3, 1, 2, 3, 4], **QUIET), 9, SONAR_PERIOD_S)
    assert got == [[2], [3], [1], [2], [3], [4], [2], [3], [1]]


def test_ideal_fires_all_every_tick():
    got = fired_order(SensorsConfig(ideal=True, polling=[2]), 3, 0.02)
    assert got == [list(range(8))] * 3


@pytest.mark.parametrize("bad", ["[8]", "[]", "[" + ",".join(["1"] * 17) + "]", "[-1, 2]"])
def test_bad_polling_is_refused(bad):
    with pytest.raises(ConfigError, match="polling"):
        load_scenario(SCENARIOS / "s1.yaml", [f"robot.sensors.polling={bad}"])


def test_range_noise_is_as_configured():
    # sigma = 5 mm + 1 % of range: at 2 m, 25 mm (within 5 % over 4,000 draws)
    cfg = SensorsConfig(sonar_noise_m=0.005, sonar_noise_per_m=0.01, sonar_dropout=0.0, specular_from_deg=90.0, specular_full_deg=90.0)
    model = SonarModel(cfg, MOUNTS, np.zeros((0, 4)), 5.0, np.random.default_rng(1))
    raw = np.full(8, 2.0)
    r = np.concatenate([model.read(k * SONAR_PERIOD_S, raw, (0.0, 0.0, 0.0)) for k in range(4000)])
    r = r[np.isfinite(r)]
    assert len(r) == 4000
    assert abs(r.mean() - 2.0) < 0.002
    assert abs(r.std() - 0.025) < 0.05 * 0.025
