"""The one options module: option names and values turned into the project's objects.

The command line (``cli``) and the study files (:mod:`campaigns.studyfile`) both build
their vehicle, driver, scenario, rigid-body settings and tyre law here, from the same
option names with the same defaults: the argument types that validate, the option groups
(a declarative argparse table) and the builders that read a parsed namespace. A study key
means what the command-line option of that name means. Nothing here parses a command line
of its own or prints.
"""

from __future__ import annotations

import argparse
import functools
import math
from pathlib import Path
from typing import Any

from kinematic.errors import InputError
from physics.engine import ALIASES, engine_names
from study.executors import MAX_JOBS

__all__ = [
    "BRUSH_OPTIONS",
    "CONTACT_OPTIONS",
    "DEFAULT_CONTACT",
    "EIGEN_SPEEDS",
    "ENGINE_CHOICES",
    "MASS_OPTIONS",
    "MAX_JOBS",
    "PHYSICS_OPTIONS",
    "SCENARIO_CHOICES",
    "SCENARIO_OPTIONS",
    "UserError",
    "add_all",
    "add_contact",
    "add_dynamic",
    "add_gains",
    "add_physics",
    "add_scenario",
    "add_vehicle",
    "apply_vehicle",
    "case_inputs",
    "complex_pole",
    "defaults",
    "degrees_in",
    "driver_gains",
    "given",
    "has_build",
    "jobs_count",
    "nonnegative_float",
    "nonzero_float",
    "number",
    "physics_settings",
    "png_file",
    "positive_float",
    "positive_int",
    "relaxation_length",
    "resolve_contact",
    "scaled_settings",
    "scenario",
    "steering",
    "tyre_contact",
    "tyre_law",
    "vehicle_build",
    "vehicle_params",
]


#: Rigid-body options (the rig's, then each engine's own), for the kinematic-model check.
PHYSICS_OPTIONS = (
    "time_step",
    "friction",
    "steer_rate",
    "physics_start",
    "tractor_mass",
    "trailer_mass",
    "contact_stiffness",
    "contact_damping",
    "solref",
    "solimp",
    "cone",
    "integrator",
    "iterations",
    "steer_kp",
)


#: Speeds at which `analyze` tabulates the dynamic model's eigenvalues, m/s.
EIGEN_SPEEDS = (0.22, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0)


#: Options the dynamic model shares with the rigid bodies (its masses come from the build).
MASS_OPTIONS = ("tractor_mass", "trailer_mass")


#: Rigid-body model names (registry names, physics/engine.py) and the old alias.
ENGINE_CHOICES = (*engine_names(), *ALIASES)


class UserError(InputError):
    """Bad input found by a command's own checks (an :class:`InputError`): one line, exit
    code 2."""


# -- argument types that validate ---------------------------------------------------------
def number(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return x


def positive_float(text: str) -> float:
    x = number(text)
    if x <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return x


def nonnegative_float(text: str) -> float:
    x = number(text)
    if x < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return x


def nonzero_float(text: str) -> float:
    x = number(text)
    if x == 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be non-zero (negative for reverse)")
    return x


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return n


def degrees_in(lo: float, hi: float, *, open_ends: bool = True):
    """An angle option in degrees, checked in degrees (the message speaks the user's unit)."""

    def parse(text: str) -> float:
        x = number(text)
        ok = lo < x < hi if open_ends else lo <= x <= hi
        if not ok:
            br = ("(", ")") if open_ends else ("[", "]")
            raise argparse.ArgumentTypeError(
                f"{text!r} deg is not allowed: must be in {br[0]}{lo:g}, {hi:g}{br[1]} deg"
            )
        return x

    return parse


def png_file(text: str) -> str:
    """A file name for a PNG picture: it must end in ``.png`` (any case)."""
    if Path(text).suffix.lower() != ".png":
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: the name must end in .png")
    return text


def jobs_count(text: str) -> int:
    n = positive_int(text)
    if n > MAX_JOBS:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: must be in [1, {MAX_JOBS}]")
    return n


def complex_pole(text: str) -> complex:
    try:
        z = complex(text.replace(" ", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a pole (a number like -0.25 or -0.2+0.1j, 1/m)"
        ) from None
    if not (math.isfinite(z.real) and math.isfinite(z.imag)):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return z


# -- option groups ----------------------------------------------------------------------
def add_vehicle(p: argparse.ArgumentParser) -> None:
    from physics.vehicle_presets import VEHICLE_NAMES

    g = p.add_argument_group("vehicle (Table 3 defaults)")
    g.add_argument(
        "--vehicle",
        choices=VEHICLE_NAMES,
        default=None,
        metavar="NAME",
        help=f"a vehicle preset, the [vehicle] section of a config file written out "
        f"(docs/presets.md): {', '.join(VEHICLE_NAMES)} (default table3); --l1, --hitch "
        "and --l2 given here win",
    )
    g.add_argument("--l1", type=positive_float, default=1.32, help="tractor wheelbase, m")
    g.add_argument(
        "--hitch",
        type=number,
        default=0.42,
        help="hitch h behind B, m (negative: ahead of B, a fifth wheel ahead of the drive "
        "axle, on every model)",
    )
    g.add_argument("--l2", type=positive_float, default=1.60, help="trailer length C-D, m")


def add_gains(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("driver gains (default: triple pole at -0.25 1/m, guide B)")
    x = g.add_mutually_exclusive_group()
    x.add_argument(
        "--gains",
        nargs=3,
        type=number,
        metavar=("K1", "K2", "K3"),
        help="HODF gains: K1 rad/rad, K2 rad/m, K3 rad/rad",
    )
    x.add_argument(
        "--poles",
        nargs=3,
        type=complex_pole,
        metavar="P",
        help="closed-loop poles in the distance domain, 1/m (e.g. -0.3 -0.2+0.1j "
        "-0.2-0.1j); forward: gains placed for guide point B; reverse: roots per metre "
        "travelled (negative: stable), placed for --guide",
    )
    g.add_argument(
        "--reverse-root",
        type=positive_float,
        default=0.3,
        metavar="A",
        help="reversing on guide D without gains given: the triple root p = +A in s, 1/m (0.3)",
    )
    x.add_argument(
        "--preset",
        choices=("default", "single-unit"),
        help="single-unit: the default K1, K2 with K3 = 0 (conclusion 4)",
    )


def add_scenario(p: argparse.ArgumentParser, speed_option: bool = True) -> None:
    g = p.add_argument_group("scenario (the paper's 6 m lane change by default)")
    g.add_argument(
        "--scenario",
        choices=SCENARIO_CHOICES,
        default=None,
        help="lane-change (default), reverse-lane-change (3 m at -0.22 m/s, guide D), "
        "steady-turn, headland-turn or path (a CSV of x, y)",
    )
    g.add_argument(
        "--config",
        metavar="FILE.toml",
        default=None,
        help="vehicle, driver, scenario and physics from a TOML file (README); options given "
        "here win",
    )
    if speed_option:
        g.add_argument(
            "--speed", type=nonzero_float, default=0.22, help="speed V, m/s (negative: reverse)"
        )
    g.add_argument(
        "--lane-width", type=number, default=None, help="lane-change: lane change H, m (6)"
    )
    g.add_argument(
        "--radius",
        type=positive_float,
        default=None,
        help="steady-turn, headland-turn: radius of the guide point's path, m (10; 6)",
    )
    g.add_argument(
        "--direction",
        choices=("left", "right"),
        default=None,
        help="steady-turn, headland-turn: the side turned to (left)",
    )
    g.add_argument(
        "--straight", type=positive_float, default=None, help="headland-turn: each leg, m (30)"
    )
    g.add_argument("--path", metavar="FILE.csv", default=None, help="path: columns x and y, m")
    g.add_argument(
        "--smoothing",
        type=positive_float,
        default=None,
        help="path: standard deviation of the Gaussian smoothing the path's curvature, m (0.5)",
    )
    g.add_argument(
        "--distance",
        type=positive_float,
        default=None,
        help="run length, m (lane-change 45; steady-turn 60 + one lap; the others the path)",
    )
    g.add_argument(
        "--start",
        choices=("eq6", "ramp"),
        default="eq6",
        help="eq6: steering preset to the first command; ramp: output ramped 0..1",
    )
    g.add_argument("--ramp-distance", type=positive_float, default=10.0, help="ramp length, m")
    g.add_argument(
        "--theta0",
        type=degrees_in(-180, 180, open_ends=False),
        default=0.0,
        help="initial heading, deg",
    )
    g.add_argument(
        "--beta0", type=degrees_in(-90, 90), default=0.0, help="initial trailer angle, deg"
    )
    g.add_argument("--guide", choices=("A", "B", "D"), default="B", help="guide point P")
    g.add_argument(
        "--steer-limit", type=degrees_in(0, 90), default=35.0, help="steering limit, deg"
    )
    g.add_argument(
        "--open-loop-steer",
        type=degrees_in(-90, 90),
        default=None,
        metavar="DEG",
        help="hold the steering at this angle, deg, instead of the driver",
    )


def add_physics(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("rigid body (both engines)")
    g.add_argument("--time-step", type=positive_float, default=None, help="s (default 1/240)")
    g.add_argument("--friction", type=positive_float, default=None, help="wheel friction (0.9)")
    g.add_argument(
        "--steer-rate",
        type=degrees_in(0, math.degrees(100.0), open_ends=False),
        default=None,
        help="steering-rate limit, deg/s (default 57.3 = 1 rad/s)",
    )
    g.add_argument(
        "--physics-start",
        choices=("no-slip", "straight"),
        default=None,
        help="no-slip: start rolling as the kinematic model assumes; straight: zero yaw rate",
    )
    g.add_argument(
        "--tractor-mass",
        type=positive_float,
        default=None,
        help="tractor chassis mass without wheels, kg (default 1100)",
    )
    g.add_argument(
        "--trailer-mass",
        type=positive_float,
        default=None,
        help="trailer body mass without wheels, kg (default 570)",
    )
    pb = p.add_argument_group("PyBullet's own")
    pb.add_argument("--contact-stiffness", type=positive_float, default=None, help="N/m (1e6)")
    pb.add_argument("--contact-damping", type=positive_float, default=None, help="N s/m (1e4)")
    mj = p.add_argument_group("MuJoCo's own (MuJoCo's names)")
    mj.add_argument(
        "--solref",
        nargs=2,
        type=number,
        default=None,
        metavar=("TIMECONST", "DAMPRATIO"),
        help="contact solref of the wheels and floor (MuJoCo's default 0.02 1)",
    )
    mj.add_argument(
        "--solimp",
        nargs=5,
        type=number,
        default=None,
        metavar=("DMIN", "DMAX", "WIDTH", "MID", "POWER"),
        help="contact solimp (MuJoCo's default 0.9 0.95 0.001 0.5 2)",
    )
    mj.add_argument(
        "--cone", choices=("pyramidal", "elliptic"), default=None, help="friction cone (elliptic)"
    )
    mj.add_argument(
        "--integrator",
        choices=("euler", "implicit", "implicitfast"),
        default=None,
        help="integrator (implicitfast)",
    )
    mj.add_argument("--iterations", type=positive_int, default=None, help="solver iterations (100)")
    mj.add_argument(
        "--steer-kp",
        type=positive_float,
        default=None,
        metavar="KP",
        help="stiffness of the steering position servos, N m/rad (1e5); a soft servo lags "
        "the command, and a stiff one needs a short step (1e6 diverges at 1/240 s)",
    )


def relaxation_length(text: str) -> float | str:
    """``--relaxation-length``: a length >= 0, m, or ``radius`` (each wheel's radius)."""
    if text == "radius":
        return text
    try:
        return nonnegative_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r} must be a length >= 0 or 'radius'") from None


def add_dynamic(p: argparse.ArgumentParser) -> None:
    from physics.dynamic import TYRE_LAW_NAMES, TYRE_PRESETS

    g = p.add_argument_group("the dynamic model's tyres (one of)")
    g.add_argument(
        "--cornering-stiffness",
        nargs=3,
        type=positive_float,
        default=None,
        metavar=("C_F", "C_R", "C_T"),
        help="linear tyres, N/rad per axle (front, rear, trailer)",
    )
    g.add_argument(
        "--tyre-fit",
        default=None,
        metavar="FILE.json",
        help="an engine's fitted law, from `trailer-xval tyre --json`",
    )
    g.add_argument(
        "--tyre-engine",
        default=None,
        metavar="ENGINE",
        help="which engine's law of --tyre-fit (needed when it holds more than one)",
    )
    g.add_argument(
        "--tyre-preset",
        choices=TYRE_PRESETS,
        default=None,
        help="a real tyre (`trailer-xval tyres` lists each with its source): its C/Fz times "
        "the static axle loads, and its friction for the brush law (default for --model "
        "dynamic: tractor-bias-mid; tractor-low/mid/high are the old names of "
        "tractor-bias-low/mid/high)",
    )
    b = p.add_argument_group("the dynamic model's tyre law")
    b.add_argument(
        "--tyre-law",
        choices=TYRE_LAW_NAMES,
        default=None,
        help="brush: the brush (Fiala) law of physics/tyre.py per axle, at the axle's static "
        "load F_z, with k = C/F_z, so that --cornering-stiffness C (N/rad per axle) is k "
        "times the axle's static load and the preset's C/Fz is k; linear: F = -C alpha "
        "(default: brush; an engine's --tyre-fit is linear, as fitted)",
    )
    b.add_argument(
        "--tyre-friction",
        type=positive_float,
        default=None,
        metavar="MU",
        help="the brush law's friction: it saturates at MU F_z (default: the preset's, "
        "0.63 / 0.67 / 0.71 for tractor-bias-low / mid / high; tractor-bias-mid's with "
        "--cornering-stiffness)",
    )
    b.add_argument(
        "--relaxation-length",
        type=relaxation_length,
        default=None,
        metavar="SIGMA",
        help="the brush law's relaxation length, m, on every axle: 0 (the default) is the "
        "plain law; 'radius' takes each axle's wheel radius, the rigid bodies' value "
        "(0.30 / 0.45 / 0.30 m by default)",
    )


#: The rigid bodies' tyre-contact options of their own (:func:`add_contact`): they need
#: ``--contact tyre``. ``--tyre-preset``, ``--tyre-friction`` and ``--relaxation-length``
#: are shared with the dynamic model where a command has it.
CONTACT_OPTIONS = ("cornering_coefficient", "load_sensitivity")
#: The options the tyre contact shares with the dynamic model's brush law.
SHARED_TYRE_OPTIONS = ("tyre_preset", "tyre_friction", "relaxation_length")


#: The rigid bodies' contact where ``--contact`` is not given: the brush tyre, a real
#: vehicle's (issue 24); ``--contact engine`` is each engine's own wheel-ground contact.
DEFAULT_CONTACT = "tyre"


def resolve_contact(a, rigid: bool = True) -> None:
    """Put :data:`DEFAULT_CONTACT` in ``a.contact`` where the command runs a rigid body
    (``rigid``) and none was given; ``a.contact_given`` keeps whether one was."""
    a.contact_given = getattr(a, "contact", None) is not None
    if not a.contact_given and rigid:
        a.contact = DEFAULT_CONTACT


def add_contact(p: argparse.ArgumentParser, shared: bool = True) -> None:
    """``--contact`` and the rigid bodies' tyre; with ``shared=False`` (a command without
    the dynamic model's options) also ``--tyre-preset``, ``--tyre-friction`` and
    ``--relaxation-length``, which otherwise :func:`add_dynamic` adds for both."""
    from physics.dynamic import TYRE_PRESETS
    from physics.tyre_contact import CONTACTS

    g = p.add_argument_group("the rigid bodies' wheel contact")
    g.add_argument(
        "--contact",
        choices=CONTACTS,
        default=None,
        help="tyre (the default; sweep: both, one section each): the contact carries the "
        "normal force only, and the brush tyre of physics/tyre.py (a relaxing deflection "
        "per wheel, k times each wheel's load from the engine, a speed controller on the "
        "driven wheels) the rest, on both engines; engine: the engine's own contact, with "
        "--friction. Tyre options: --tyre-preset, --cornering-coefficient, "
        "--tyre-friction, --relaxation-length, --load-sensitivity",
    )
    g.add_argument(
        "--cornering-coefficient",
        nargs=3,
        type=positive_float,
        default=None,
        metavar=("K_F", "K_R", "K_T"),
        help="--contact tyre: k = C_alpha / F_z per axle (front, rear, trailer), 1/rad, "
        "times each wheel's own load from the engine (default: the preset's, 2.64 for "
        "tractor-mid). The dynamic model's --cornering-stiffness C (N/rad per axle) is k "
        "times the axle's static load: C = k F_z; an engine's --tyre-fit is the fitted "
        "law of the engine's own contact, not this tyre",
    )
    g.add_argument(
        "--load-sensitivity",
        nargs=2,
        type=positive_float,
        default=None,
        metavar=("F_ZN", "RATIO"),
        help="--contact tyre: a degressive k(F_z), TMeasy's two-point form (Rill; Project "
        "Chrono 10.0.0 ChTMeasyTire): F_ZN the nominal wheel load, N, at which k is the "
        "given coefficient, and RATIO = k(2 F_ZN) / k(F_ZN), in (5/6, 1] (Chrono's truck "
        "tyre 0.9256); default off",
    )
    if shared:
        return
    g.add_argument(
        "--tyre-preset",
        choices=TYRE_PRESETS,
        default=None,
        help="--contact tyre: a real tyre (`trailer-xval tyres` lists each with its source), "
        "its k on every axle and its mu (the dynamic model's presets; default "
        "tractor-bias-mid, whose old name is tractor-mid)",
    )
    g.add_argument(
        "--tyre-friction",
        type=positive_float,
        default=None,
        metavar="MU",
        help="--contact tyre: the brush law's and the friction circle's mu (default: the "
        "preset's, 0.63 / 0.67 / 0.71)",
    )
    g.add_argument(
        "--relaxation-length",
        type=relaxation_length,
        default=None,
        metavar="SIGMA",
        help="--contact tyre: the relaxation length, m, > 0, on every axle, or 'radius' "
        "(the default: each axle's wheel radius, 0.30 / 0.45 / 0.30 m)",
    )


def tyre_contact(a, build=None):
    """The rigid bodies' tyre (:class:`physics.tyre_contact.TyreContact`) the options give,
    or None for ``--contact engine`` (or no ``--contact`` where :func:`resolve_contact` has
    not put the default in); UserError for an option that does not fit the contact."""
    from physics.tyre import LoadSensitivity
    from physics.tyre_contact import TyreContact

    contact = getattr(a, "contact", None) or "engine"
    own = list(CONTACT_OPTIONS)
    if not hasattr(a, "tyre_law"):  # no dynamic model here: the shared ones are ours
        own += SHARED_TYRE_OPTIONS
    if contact == "engine":
        for opt in own:
            if getattr(a, opt, None) is not None:
                raise UserError(
                    f"--{opt.replace('_', '-')} applies to --contact tyre only (the engine's "
                    "own contact has no tyre)"
                )
        return None
    if getattr(a, "friction", None) is not None:
        default = "" if getattr(a, "contact_given", True) else " (the default)"
        raise UserError(
            f"--friction {a.friction:g} is not allowed with --contact tyre{default}: it is "
            "the engine contact's friction (give the tyre's with --tyre-friction, or "
            "--contact engine)"
        )
    build = build or vehicle_build(a)
    radii = tuple(build.wheel_radius(axle) for axle in ("front", "rear", "trailer"))
    changes = {}
    sigma = getattr(a, "relaxation_length", None)
    if sigma == 0:
        raise UserError(
            "--relaxation-length 0 is not allowed with --contact tyre: the rigid bodies "
            "stop, where the plain brush law is undefined; give a length > 0 m or 'radius'"
        )
    if sigma not in (None, "radius"):
        changes["relaxation_length"] = (sigma, sigma, sigma)
    if getattr(a, "cornering_coefficient", None):
        changes["cornering_coefficient"] = tuple(a.cornering_coefficient)
        changes["preset"] = "given"
    if getattr(a, "tyre_friction", None):
        changes["friction"] = a.tyre_friction
    if getattr(a, "load_sensitivity", None):
        nominal, ratio = a.load_sensitivity
        changes["load_sensitivity"] = LoadSensitivity(nominal, ratio)
    return TyreContact.from_preset(getattr(a, "tyre_preset", None) or "tractor-mid", radii,
                                   **changes)  # fmt: skip


def _linear_law(a, params, build, required: bool):
    """The linear law the options give (None if none given and not required)."""
    from physics.dynamic import tyre_preset

    if getattr(a, "cornering_coefficient", None) and not (a.cornering_stiffness or a.tyre_fit):
        from physics.dynamic import TyreLaw, static_axle_loads

        loads = static_axle_loads(params, build.mass_properties(params))
        ks = a.cornering_coefficient
        axles = ("front", "rear", "trailer")
        return TyreLaw(
            "cornering", *(k * loads[x] for k, x in zip(ks, axles, strict=True)),
            source=f"--cornering-coefficient {' '.join(f'{k:g}' for k in ks)} 1/rad times "
            "each axle's static load",
        )  # fmt: skip
    given = [o for o in ("cornering_stiffness", "tyre_fit", "tyre_preset") if getattr(a, o)]
    if len(given) > 1:
        raise UserError(
            f"--{given[0].replace('_', '-')} and --{given[1].replace('_', '-')} are not "
            "allowed together: give one tyre law"
        )
    if a.tyre_engine and not a.tyre_fit:
        raise UserError("--tyre-engine applies to --tyre-fit only")
    if a.cornering_stiffness:
        from physics.dynamic import TyreLaw

        c_f, c_r, c_t = a.cornering_stiffness
        return TyreLaw("cornering", c_f, c_r, c_t, source="--cornering-stiffness")
    if a.tyre_fit:
        from campaigns.cornering import load_tyre_law

        engine = a.tyre_engine
        if engine is not None:
            from physics.engine import canonical_engine

            engine = canonical_engine(engine)
        return load_tyre_law(a.tyre_fit, engine)
    if a.tyre_preset or required:
        return tyre_preset(a.tyre_preset or "tractor-mid", params, build.mass_properties(params))
    return None


#: The brush law's options (:func:`tyre_law`), by destination.
BRUSH_OPTIONS = ("tyre_friction", "relaxation_length")


def tyre_law(a, params, build, required: bool):
    """The dynamic model's tyre law from the options (None if none given and not required):
    the brush law (the default) on the small-slip stiffness of ``--cornering-stiffness`` or
    the preset, or the linear law itself; an engine's ``--tyre-fit`` stays linear."""
    from physics.dynamic import brush_tyre, preset_friction

    law = _linear_law(a, params, build, required)
    name = getattr(a, "tyre_law", None)
    brush_given = [o for o in BRUSH_OPTIONS if getattr(a, o, None) is not None]
    if law is None:
        given = [o for o in ("tyre_law", *BRUSH_OPTIONS) if getattr(a, o, None) is not None]
        if given:
            raise UserError(
                f"--{given[0].replace('_', '-')} needs a tyre law for the dynamic model: "
                "give --tyre-preset, --cornering-stiffness or --tyre-fit"
            )
        return None
    if a.tyre_fit and name == "brush":
        raise UserError(
            "--tyre-law brush is not allowed with --tyre-fit: an engine's fitted law is "
            "linear (give --tyre-law linear, or none)"
        )
    if name == "linear" or a.tyre_fit:
        if brush_given:
            raise UserError(
                f"--{brush_given[0].replace('_', '-')} applies to --tyre-law brush only"
            )
        return law
    mass = build.mass_properties(params)
    mu = a.tyre_friction or preset_friction(a.tyre_preset or "tractor-mid")
    # With --contact tyre the rigid bodies' tyre relaxes over the wheel radius by default:
    # the dynamic model takes the same, so that the two integrate one tyre.
    default = "radius" if getattr(a, "contact", None) == "tyre" else 0.0
    sigma = default if a.relaxation_length is None else a.relaxation_length
    if sigma == "radius":
        sigmas = tuple(build.wheel_radius(axle) for axle in ("front", "rear", "trailer"))
    else:
        sigmas = (sigma, sigma, sigma)
    return brush_tyre(law, params, mass, mu, sigmas)


# -- building the objects from arguments ----------------------------------------------
def vehicle_params(a):
    from kinematic.params import VehicleParams

    return VehicleParams(l1=a.l1, h=a.hitch, l2=a.l2)


#: The commands whose dynamic model takes a preset's build from its parts.
DYNAMIC_COMMANDS = ("simulate", "analyze", "replay")

#: The geometry a vehicle preset fills: its [vehicle] key -> the option's destination.
VEHICLE_KEYS = {"l1": "l1", "h": "hitch", "l2": "l2"}


def apply_vehicle(a, explicit: set[str]) -> None:
    """Fill the geometry from ``--vehicle NAME``, unless an option of it is in ``explicit``
    (the destinations given on the command line, or a study's keys): the preset is the
    ``[vehicle]`` section it stands for (:mod:`physics.vehicle_presets`)."""
    name = getattr(a, "vehicle", None)
    if name is None:
        return
    from physics.vehicle_presets import vehicle_preset

    preset = vehicle_preset(name)
    for key, dest in VEHICLE_KEYS.items():
        if dest not in explicit and hasattr(a, dest):
            setattr(a, dest, preset.values()[key])


def has_build(a) -> bool:
    """Whether the vehicle has a rigid-body build: a preset without one (its source gives
    no masses) runs on the kinematic models only."""
    from physics.vehicle_presets import vehicle_preset

    name = getattr(a, "vehicle", None)
    if name is None:
        return True
    preset = vehicle_preset(name)
    return preset.build is not None or preset.dynamic_build() is not None


def driver_gains(a, params):
    """The driver's gains. In reverse (a negative speed) ``--poles`` are roots per metre
    travelled, as ``analyze`` reports them (negative: stable), placed for the guide point
    with p = -root in s; with no gains given, reversing on guide D (the reverse lane change)
    takes the reverse design (:func:`kinematic.driver.reverse_gains`, ``--reverse-root``)."""
    from kinematic.driver import (
        Gains,
        gains_for_guide,
        gains_from_poles,
        preset_gains,
        reverse_gains,
    )

    speed = getattr(a, "speed", None) or 0.22
    guide = getattr(a, "guide", None) or "B"
    if a.gains is not None:
        return Gains(*a.gains)
    if a.poles is not None:
        if speed < 0:
            return gains_for_guide([-z for z in a.poles], guide, params)
        return gains_from_poles(a.poles, params)
    if a.preset is None and speed < 0 and guide == "D":
        return reverse_gains(params, getattr(a, "reverse_root", None) or 0.3, "D")
    return preset_gains(a.preset or "default", params)


#: Each scenario's own options: dest -> the Scenario factory's keyword.
SCENARIO_OPTIONS = {
    "lane-change": {"lane_width": "lane_width"},
    "reverse-lane-change": {"lane_width": "lane_width"},
    "steady-turn": {"radius": "radius", "direction": "direction"},
    "headland-turn": {"radius": "radius", "straight": "straight", "direction": "direction"},
    "path": {"path": "path", "smoothing": "smoothing"},
}


SCENARIO_CHOICES = tuple(SCENARIO_OPTIONS)


def scenario(a, speed=None):
    from kinematic.paths import read_path_csv
    from kinematic.scenarios import make_scenario

    name = a.scenario or "lane-change"
    own = SCENARIO_OPTIONS[name]
    for dest in sorted({d for opts in SCENARIO_OPTIONS.values() for d in opts} - set(own)):
        if getattr(a, dest) is not None:
            users = [n for n, opts in SCENARIO_OPTIONS.items() if dest in opts]
            raise UserError(
                f"--{dest.replace('_', '-')} {getattr(a, dest)} is not allowed with --scenario "
                f"{name}: it applies to --scenario {' and '.join(users)}"
            )
    options = {kw: getattr(a, dest) for dest, kw in own.items() if getattr(a, dest) is not None}
    if name == "path":
        if a.path is None:
            raise UserError("--scenario path needs --path FILE.csv (columns x and y, m)")
        options["path"] = read_path_csv(a.path, options.pop("smoothing", 0.5))
    if a.distance is not None:
        options["distance"] = a.distance
    return make_scenario(
        name,
        speed=a.speed if speed is None else speed,
        start=a.start,
        ramp_distance=a.ramp_distance,
        theta0=math.radians(a.theta0),
        beta0=math.radians(a.beta0),
        **options,
    )


def steering(a, scenario, gains):
    from kinematic.driver import HODFDriver, OpenLoopSteering

    limit = math.radians(a.steer_limit)
    if a.open_loop_steer is not None:
        return OpenLoopSteering(math.radians(a.open_loop_steer), steer_limit=limit)
    return HODFDriver.for_scenario(
        scenario, gains, guide=a.guide, steer_limit=limit, params=vehicle_params(a)
    )


def given(a, fields: dict[str, tuple[str, object]]) -> dict[str, object]:
    """Options the user gave, as dataclass fields: {option dest: (field, convert)}."""
    return {
        field: convert(getattr(a, dest))
        for dest, (field, convert) in fields.items()
        if getattr(a, dest) is not None
    }


def physics_settings(a):
    """The rigid bodies' settings: the options given, else the defaults scaled with the
    vehicle preset's build (:mod:`physics.scaling`; exactly the defaults for table3, and
    for a mass given on the command line, which varies the one vehicle)."""
    from physics.settings import PhysicsSettings

    same = float
    tyre = tyre_contact(a)
    extra = {} if tyre is None else {"tyre": tyre}
    extra |= scaled_settings(a)
    return PhysicsSettings.from_options(**extra | given(a, {
        "time_step": ("time_step", same),
        "friction": ("friction", same),
        "steer_rate": ("steer_rate", math.radians),  # deg/s on the command line
        "contact_stiffness": ("contact_stiffness", same),
        "contact_damping": ("contact_damping", same),
        "physics_start": ("start", str),
        "solref": ("solref", tuple),
        "solimp": ("solimp", tuple),
        "cone": ("cone", str),
        "integrator": ("integrator", str),
        "iterations": ("iterations", int),
        "steer_kp": ("steer_kp", same),
    }))  # fmt: skip


def scaled_settings(a) -> dict[str, float]:
    """The engine settings :func:`physics.scaling.engine_settings` gives the vehicle
    preset's build (none for a preset without one)."""
    from physics.rig import VehicleBuild
    from physics.scaling import engine_settings
    from physics.vehicle_presets import vehicle_preset

    name = getattr(a, "vehicle", None)
    preset = None if name is None else vehicle_preset(name)
    if preset is not None and preset.build is None:
        return {}
    return engine_settings(VehicleBuild(**(preset.build if preset else {})))


def vehicle_build(a):
    """The rigid body's masses and sizes: the preset's (the build sheet's defaults for
    table3), with the masses given on the CLI; a preset without a build is refused in one
    line naming what its source lacks."""
    from physics.rig import VehicleBuild
    from physics.vehicle_presets import vehicle_preset

    preset = None if getattr(a, "vehicle", None) is None else vehicle_preset(a.vehicle)
    if preset is not None and preset.build is None:
        masses = given(a, {"tractor_mass": ("tractor_mass", float),
                           "trailer_mass": ("trailer_mass", float)})  # fmt: skip
        dynamic = preset.dynamic_build()
        # Only the dynamic model takes a build from parts: `simulate --model dynamic`,
        # `analyze` and `replay`; a study and the engine commands need the rigid bodies.
        rigid = (
            getattr(a, "command", None) not in DYNAMIC_COMMANDS
            or getattr(a, "model", None) in ENGINE_CHOICES
        )
        if dynamic is not None and not rigid and not masses:
            return dynamic
        if dynamic is not None and masses:
            raise UserError(
                f"--{next(iter(masses)).replace('_', '-')} is not allowed with --vehicle "
                f"{preset.name}: its masses are its source's parts (docs/presets.md)"
            )
        models = preset.models
        raise UserError(
            f"--vehicle {preset.name} runs on the {', '.join(models[:-1])} and {models[-1]} "
            f"models only: it has no rigid-body build, missing {'; '.join(preset.missing)} "
            "(docs/presets.md)"
        )
    return VehicleBuild(**(preset.build if preset else {}), **given(a, {
        "tractor_mass": ("tractor_mass", float),
        "trailer_mass": ("trailer_mass", float),
    }))  # fmt: skip


def add_all(p: argparse.ArgumentParser) -> None:
    """Every option group a run of one scenario takes (those of ``compare``)."""
    add_scenario(p)
    add_vehicle(p)
    add_gains(p)
    add_physics(p)
    add_dynamic(p)
    add_contact(p)


@functools.cache
def defaults() -> dict[str, Any]:
    """The options' defaults: a study key means what the option of that name means."""
    p = argparse.ArgumentParser(add_help=False)
    add_all(p)
    return vars(p.parse_args([]))


def case_inputs(values: dict[str, Any], engine: str | None = None):
    """(scenario, params, steering, settings, build) of option ``values`` (by destination
    name), the defaults filling the rest; with ``engine``, settings it would not run as
    given (MuJoCo's solref time constant against the step) are a ValueError too."""
    from physics.engine import engine_spec

    a = argparse.Namespace(**(defaults() | values))
    apply_vehicle(a, set(values))
    params = vehicle_params(a)
    g = driver_gains(a, params)
    sc = scenario(a)
    settings = physics_settings(a)
    if engine is not None:
        settings.check_for([engine_spec(engine).settings])
    return sc, params, steering(a, sc, g), settings, vehicle_build(a)
