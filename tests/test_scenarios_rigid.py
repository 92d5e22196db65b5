"""The steady turn and the headland turn on every rigid-body engine of the registry.

Each engine runs through ``physics.loop.simulate_rigid(..., engine=name)`` for every name
of ``physics.engine.engine_names()``, so a new engine is checked without a new test.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from compare.comparison import pair_metrics
from kinematic.driver import HODFDriver, default_gains
from kinematic.exact import simulate_exact
from kinematic.params import VehicleParams
from kinematic.scenarios import SteadyTurn, completion, headland_turn, steady_turn
from physics.engine import engine_names
from physics.loop import simulate_rigid

TABLE3 = VehicleParams()
GAINS = default_gains(TABLE3)
ENGINES = engine_names()
CENTRE = (0.0, 10.0)  # of the default steady turn, 10 m to the left


def off_tracking(traj, s_from: float) -> np.ndarray:
    """R_A - R_D about the circle's centre, per sample with s >= s_from, m."""
    sel = traj["s"] >= s_from
    r = {
        p: np.hypot(traj[f"x_{p}"][sel] - CENTRE[0], traj[f"y_{p}"][sel] - CENTRE[1]) for p in "AD"
    }
    return r["A"] - r["D"]


def driver(scenario) -> HODFDriver:
    return HODFDriver.for_scenario(scenario, GAINS, params=TABLE3)


@functools.cache
def headland(engine: str, speed: float):
    """The headland turn at ``speed`` on ``engine``, run once per module (two tests check
    the 2 m/s run); its arrays read-only, so that no test changes another's input."""
    sc = headland_turn(speed=speed)
    traj = simulate_rigid(sc, TABLE3, driver(sc), engine=engine)
    for arr in (*traj.channels.values(), *traj.extra.values()):
        arr.setflags(write=False)
    return traj


@functools.cache
def headland_exact(speed: float, steer_rate: float | None = None):
    """The exact model of the headland turn at ``speed`` (with the rig's steering-rate limit
    if ``steer_rate``): the same for every engine, so run once per module."""
    sc = headland_turn(speed=speed)
    traj = simulate_exact(sc, TABLE3, driver(sc), steer_rate=steer_rate)
    for arr in (*traj.channels.values(), *traj.extra.values()):
        arr.setflags(write=False)
    return traj


@pytest.mark.parametrize("engine", ENGINES)
def test_steady_turn_off_tracking_at_0_22_within_5_mm_of_exact(engine) -> None:
    # The steady turn of 10 m at 0.22 m/s, started in its steady state (the trailer at
    # beta_G, the steering at atan(l1 / R) by Eq. 6, every body rolling without slip),
    # so that 15 m (16,400 steps) show the steady turn without the 60 m settle of the
    # default scenario. The steady state is the same all round the circle; the rigid body's
    # own start transient dies within a trailer length (l2 = 1.6 m), and from 5 m on its
    # off-tracking R_A - R_D is within 5 mm of the exact 0.2066 m (measured 1.43 mm for
    # PyBullet). The exact model holds it to the integrator's tolerance (measured 7e-12 m).
    turn = SteadyTurn(10.0, TABLE3)
    sc = steady_turn(distance=15.0, beta0=turn.beta)
    exact = off_tracking(simulate_exact(sc, TABLE3, driver(sc)), 5.0)
    assert np.max(np.abs(exact - turn.off_tracking)) < 2.5e-11
    rigid = simulate_rigid(sc, TABLE3, driver(sc), engine=engine)
    assert rigid.ok
    err = np.max(np.abs(off_tracking(rigid, 5.0) - turn.off_tracking))
    assert err < 0.005, f"{engine}: off-tracking {1000 * err:.2f} mm from the exact value"


#: Where the settle test's 5 m window starts: the exact model is itself within 0.17 mm of
#: the steady off-tracking from 35 m on (measured: 14.6 mm at 20 m, 1.12 mm at 30 m, 0.17 mm
#: at 35 and 40 m, 0.0016 mm at the scenario's 60 m), so the rigid bodies' error there is
#: theirs, not the transient's.
SETTLED_FROM = 35.0  # m
#: Off-tracking error over the 5 m after SETTLED_FROM, measured: 0.363 mm for PyBullet and
#: 0.566 mm for MuJoCo (after the scenario's whole 60 m settle 0.751 and 0.608 mm; over the
#: whole last lap, the README's figures, 1.42 and 0.61 mm). Bounds about 3x these, inside
#: the README's target of 5 mm.
SETTLED_BOUND = {"pybullet": 0.0011, "mujoco": 0.0017}  # m


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
def test_default_steady_turn_settles_to_the_exact_off_tracking(engine) -> None:
    # The default scenario from its straight start: once the start transient has died
    # (SETTLED_FROM) the off-tracking is within a few mm of the exact value. The run stops
    # 5 m later (40 m, 43,600 steps at 0.22 m/s, against 65 m for the scenario's own 60 m
    # settle and 134,000 steps for the whole lap): the steady turn itself is the steady
    # start's test above, the whole lap campaigns.figures' (README).
    sc = steady_turn(distance=SETTLED_FROM + 5.0)
    rigid = simulate_rigid(sc, TABLE3, driver(sc), engine=engine)
    assert rigid.ok
    assert rigid["s"][-1] >= SETTLED_FROM + 5.0 - 0.01
    turn = SteadyTurn(10.0, TABLE3)
    err = np.max(np.abs(off_tracking(rigid, SETTLED_FROM) - turn.off_tracking))
    bound = SETTLED_BOUND.get(engine, 0.005)  # an engine not measured yet: the target
    assert err < bound, f"{engine}: off-tracking {1000 * err:.2f} mm from the exact value"


#: Measured max cross-track deviation from the exact model (worst of A, B, D) for
#: PyBullet: 0.0391 and 0.0833 m at 1 and 2 m/s. Bounds: about 2x these. (0.5 m/s, 0.0188
#: m, is no longer run here: its 37,800 steps per engine were a fifth of this module's time,
#: and the low speeds' completion is the steady turns' above and the 0.22 m/s lane change's.)
HEADLAND_BOUND = {1.0: 0.08, 2.0: 0.17}


@pytest.mark.parametrize("speed", sorted(HEADLAND_BOUND))
@pytest.mark.parametrize("engine", ENGINES)
def test_headland_turn_completes_on_every_engine(engine, speed) -> None:
    # Completes: the end (78.85 m) reached with status ok and B within 5 cm of the return
    # leg (measured 11.4 and 13.2 mm for PyBullet at 1 and 2 m/s).
    rigid = headland(engine, speed)
    done = completion(rigid, headland_turn(speed=speed))
    assert done["complete"], f"{engine} at {speed} m/s: {done}"
    assert done["final_deviation"] < 0.03
    assert pair_metrics(headland_exact(speed), rigid).worst < HEADLAND_BOUND[speed]


@pytest.mark.parametrize("engine", ENGINES)
def test_headland_deviation_is_mostly_the_steering_rate_limit(engine) -> None:
    # At 2 m/s the engine is 0.083 m off the exact model (above). The exact model with the
    # rig's own steering-rate limit (1 rad/s) is 0.074 m off the exact model without it,
    # and 0.017 m from the engine (measured, PyBullet): the steering cannot follow the
    # steps of curvature where the U-turn begins and ends, and that, not tyre slip, is
    # most of the deviation. Bounds about 2x the measured figures.
    rigid = headland(engine, 2.0)  # the run the test above checks at 2 m/s
    rate = rigid.settings["steer_rate"]
    assert rate == pytest.approx(1.0)
    limited = headland_exact(2.0, rate)
    free = headland_exact(2.0)
    assert pair_metrics(free, limited).worst > 0.05
    assert pair_metrics(limited, rigid).worst < 0.035
