"""The failure classifier: each kind of path break, staged with a scripted policy on a hand-placed scene."""

import numpy as np
import pytest

import chainenv
from chainenv import Led, make_action
from evaluation.failures import BreakRecorder

CHAIN, EXPLORE, SEARCH = 2, 1, 0
PREY = np.array([0.9, 0.0])


class Script:
    """Two chain robots (green at 0.3 m, yellow at 0.6 m: a path to the prey at 0.9 m) and an idle third robot;
    from step `at`, robot `who` drives with `wheels`, shows `led` and reports `behaviour` (until step `until`)."""

    def __init__(self, at, who, wheels=(0.0, 0.0), led=None, behaviour=None, until=10**9, report=True):
        self.at, self.who, self.wheels, self.led, self.behaviour, self.until = at, who, wheels, led, behaviour, until
        self.report = report
        self.step = 0

    def reset(self, agents, seed):
        self.agents = agents

    def act(self, observations):
        self.step += 1
        leds = [Led.GREEN, Led.YELLOW, Led.OFF]
        wheels = [(0.0, 0.0)] * 3
        if self.at <= self.step < self.until:
            wheels[self.who] = self.wheels
            if self.led is not None:
                leds[self.who] = self.led
        return {a: make_action(*wheels[i], leds[i]) for i, a in enumerate(self.agents)}

    @property
    def behaviours(self):
        if not self.report:
            return None
        b = np.array([CHAIN, CHAIN, SEARCH])
        if self.behaviour is not None and self.at <= self.step < self.until:
            b[self.who] = self.behaviour
        return b


def staged_breaks(policy, steps=40, yellow_range=0.6, headings=(0.0, 0.0, 0.0)):
    env = chainenv.parallel_env(n_robots=3, prey_distance=0.9, ir_noise=0.0, camera_distance_noise=0.0,
                                camera_bearing_noise=0.0)
    ranges = np.full((3, 4), 0.6)
    ranges[:, 0] = 0.8  # red
    ranges[0, 3] = yellow_range  # robot 0's range for yellow: how far it sees robot 1
    scene = chainenv.Scene(positions=np.array([[0.3, 0.0], [0.6, 0.0], [-1.5, -1.5]]),
                           headings=np.array(headings), prey=PREY, ranges=ranges)
    observations, _ = env.reset(seed=0, options={"scene": scene})
    policy.reset(env.possible_agents, 0)
    recorder = BreakRecorder()
    recorder(env, policy)
    for _ in range(steps):
        env.step(policy.act(observations))
        recorder(env, policy)
    return recorder.result


def test_a_path_held_without_break_has_none_and_counts_its_chain():
    result = staged_breaks(Script(at=10**9, who=1))
    assert result.breaks == []
    assert result.steps == 41 and result.path_steps == 40, "every LED is off at reset, then the path holds"
    assert result.max_chain_robots == 2 and result.max_reach == pytest.approx(0.6, abs=1e-6)
    assert result.mean_chains == pytest.approx(40 / 41) and result.multi_chain_share == 0.0


def test_the_tail_leaving_is_tail_left_and_a_quick_return_is_a_flicker():
    result = staged_breaks(Script(at=5, who=1, led=Led.OFF, behaviour=EXPLORE, until=7))
    assert [b.cause for b in result.breaks] == ["tail left"]
    gap = result.breaks[0]
    assert gap.tail_behaviour == CHAIN
    assert gap.robots == 2
    assert gap.held == pytest.approx(3 * 0.12), "from step 1 (first lit) to step 4, as the env counts"
    assert gap.restored_after == pytest.approx(2 * 0.12), "the path is back two steps later"


def test_a_middle_member_leaving_is_member_left_and_a_break_never_restored_stays_open():
    result = staged_breaks(Script(at=5, who=0, led=Led.OFF, behaviour=SEARCH))
    assert [b.cause for b in result.breaks] == ["member left"]
    assert result.breaks[0].restored_after == np.inf


def test_a_colour_change_without_behaviour_change_is_led_changed():
    result = staged_breaks(Script(at=5, who=1, led=Led.BLUE))
    assert [b.cause for b in result.breaks] == ["led changed"]


def test_without_reported_behaviours_a_tail_going_dark_is_led_changed():
    result = staged_breaks(Script(at=5, who=1, led=Led.OFF, report=False))
    assert [b.cause for b in result.breaks] == ["led changed"]


def test_a_tail_drifting_from_the_prey_is_gap_edge():
    # robot 1 drives sideways (+y): it stays linked to robot 0 (0.46 m < 0.6 m) while its gap to the prey passes 0.30 m
    result = staged_breaks(Script(at=1, who=1, wheels=(1.0, 1.0)), headings=(0.0, np.pi / 2, 0.0))
    assert [b.cause for b in result.breaks] == ["gap edge"]


def test_two_members_drifting_apart_is_link_stretched():
    # robot 0 drives sideways (-y): it still sees the nest (0.6 m range) but loses robot 1 beyond 0.4 m first
    result = staged_breaks(Script(at=1, who=0, wheels=(1.0, 1.0)), yellow_range=0.4,
                           headings=(-np.pi / 2, 0.0, 0.0))
    assert [b.cause for b in result.breaks] == ["link stretched"]


def test_the_failures_command_resumes_and_summarises(tmp_path):
    import json

    from evaluation import PolicySpec, Setup
    from evaluation.failure_report import run_failures

    lines, summary = run_failures(PolicySpec("reference"), [Setup(5, 0.6)], [0, 1], 200.0, tmp_path, workers=1)
    first = lines.read_text().splitlines()
    assert len(first) == 2 and {json.loads(x)["seed"] for x in first} == {0, 1}
    with lines.open("a") as f:
        f.write('{"cut short by a kill')  # a half-written last line
    run_failures(PolicySpec("reference"), [Setup(5, 0.6)], [0, 1, 2], 200.0, tmp_path, workers=1)
    kept = lines.read_text().splitlines()
    assert kept[2] == '{"cut short by a kill', "the cut line is left as it was, and ignored"
    assert sorted(json.loads(x)["seed"] for x in kept[:2] + kept[3:]) == [0, 1, 2], "only seed 2 was run again"
    assert "| 5x0.6 | 3 |" in summary.read_text()
