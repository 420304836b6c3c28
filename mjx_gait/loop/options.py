"""The closed-loop studies' options: one frozen record per demo or study of `mjx-gait steer`,
no JAX, MuJoCo or NumPy at import (the command line reads them before the physics loads).

Each field carries its help text and its parser (`sim/records.py`), so the same record is
built from a YAML file (``--config FILE.yaml``), ``--set key=value`` and the command line's
options, with the same checks; the ``steer`` parser is generated from these records
(`mjx_gait/steer.py`). Units are in the names: ``_mm``, ``_deg``, ``_s``, ``_mm_s``; genomes
are A_FL, A_HL, K_FL, K_HL, O_FL, O_HL (degrees) and w_sw (rad/s).
"""

from __future__ import annotations

import dataclasses

from mjx_gait.loop.fields import (AMBLE_GENOME, STEER_GENOME, count, distinct_families,
                                  families, gain_field, genome, genome_field, genomes, int_in,
                                  integer, nonnegative, numbers, png_field, positive,
                                  robot_field, seconds_field, text)
from mjx_gait.opt import registry as opt_registry
from mjx_gait.sim import checks
from mjx_gait.sim import gaits as gaits_lib
from mjx_gait.sim.records import option

#: Where a loop across gait families starts (`steer evolve --start-on`, `evolve.Study`).
START_ON = ("first", "fast")
#: How the evolved supervisor combines its signals (`policy.COMBINE` holds their supervisors).
COMBINE_RULES = ("sum", "any")
#: The final choice's rules on the validation worlds (`steer evolve --choose`).
CHOOSE_RULES = ("falls", "safest")

#: The optimisers `steer evolve` takes (`opt/registry.py`'s entries marked `steer`).
EVOLVE_ALGORITHMS = opt_registry.names(steer=True)


_frozen = dataclasses.dataclass(frozen=True)


# --- the records ---------------------------------------------------------------------------------
@_frozen
class Frames:
    """A clip's frames."""

    fps: float = option(15.0, parse=positive, help="frames per second (default 15)")
    width: int = option(320, help="clip frame width px (default 320)")
    height: int = option(240, help="clip frame height px (default 240)")
    force: bool = option(False, help="overwrite an existing clip (as `steer --force`)")


@_frozen
class PI:
    """The heading PI controller's gains."""

    kp: float = option(0.05, help="proportional gain of the heading controller, 1/deg "
                                  "(default 0.05)")
    ki: float = option(0.005, help="integral gain, 1/(deg s) (default 0.005)")


@_frozen
class Guidance(PI):
    """Waypoint guidance on the square (or a course) and the top view."""

    side_mm: float = option(2000.0, parse=positive, help="the square's side (mm), default 2000")
    radius_mm: float = option(500.0, parse=positive,
                              help="turn onto the next segment this far before a corner; the "
                                   "end is reached within it (mm, default 500)")
    lookahead_mm: float = option(300.0, parse=positive,
                                 help="the aim point's distance ahead along the segment (mm), "
                                      "default 300")
    gain: float = gain_field()
    seconds: float = seconds_field(200.0)
    png: str | None = png_field()


@_frozen
class YawOptions:
    """`steer yaw`: the yaw rate against the steering input."""

    genome: tuple = genome_field(STEER_GENOME, "the slow crawl")
    steer: tuple = option((-1.0, -0.5, 0.0, 0.5, 1.0), metavar="S,S,...",
                          parse=numbers(lambda v: abs(v) <= 1, "steering inputs must be in "
                                        "[-1, 1]"),
                          help="steering inputs in [-1, 1], comma-separated (default "
                               "-1,-0.5,0,0.5,1; write --steer=-1,0,1 for a list that starts "
                               "with a minus)")
    gain: float = gain_field()
    seconds: float = seconds_field(6.0)
    gait: str = option(gaits_lib.DEFAULT, choices=gaits_lib.NAMES,
                       help=f"the CPG's gait family (sim/gaits.py), default {gaits_lib.DEFAULT}")


@_frozen
class HeadingOptions(PI):
    """`steer heading`: a heading step, the PI controller on the sensed yaw."""

    genome: tuple = genome_field(STEER_GENOME, "the slow crawl")
    heading_deg: float = option(45.0, help="the heading setpoint (deg, positive = left), "
                                           "default 45")
    band_deg: float = option(5.0, parse=positive, help="settled once the error stays within "
                                                       "this band (deg), default 5")
    gain: float = gain_field()
    seconds: float = seconds_field(30.0)


@_frozen
class PathOptions(Guidance):
    """`steer path`: follow a square with the heading controller."""

    genome: tuple = genome_field(STEER_GENOME, "the slow crawl")


@_frozen
class FeedbackOptions:
    """`steer feedback`: posture feedback against the amble."""

    genome: tuple = genome_field(AMBLE_GENOME, "the fast amble")
    roll_gains: tuple = option((0.0, 0.25, 0.5, 1.0), parse=numbers(),
                               help="roll feedback gains to try, knee deg per deg of body roll, "
                                    "comma-separated (default 0,0.25,0.5,1)")
    pitch_gain: float = option(0.0, help="pitch feedback gain, knee deg per deg of body pitch "
                                         "(default 0)")
    paw_heights: tuple = option((0.0,), parse=numbers(lambda v: 0 <= v <= 1,
                                                      "each must be in [0, 1]"),
                                help="shares in [0, 1] of the paw-height-keeping knee "
                                     "(LoopOptions.paw_height), comma-separated (default 0)")
    seconds: float = seconds_field(6.0)


@_frozen
class SwitchOptions:
    """`steer switch`: gait switching on a floor that turns rough."""

    gaits: tuple | None = option(None, parse=genomes, metavar="G1;G2",
                                 help="the gaits, fastest first, separated by ';' (default: the "
                                      f"fast amble {AMBLE_GENOME}, then the slow crawl "
                                      f"{STEER_GENOME})")
    worlds: int = option(64, parse=count, help="randomised flat-then-rough worlds, 1..4096 "
                                               "(default 64)")
    roughness_mm: float = option(35.0, parse=positive, help="height of the rough part of the "
                                                            "floor (mm), default 35")
    seconds: float = seconds_field(checks.DEFAULT_SECONDS)
    up_deg: float = option(12.0, parse=positive, help="filtered tilt (deg) above which to "
                                                      "switch up, default 12")
    down_deg: float = option(3.0, parse=positive, help="... and below which to switch back "
                                                       "down (deg), default 3")
    filter_s: float = option(0.5, parse=positive, help="tilt filter time constant (s), "
                                                       "default 0.5")
    dwell_s: float = option(1.0, parse=positive, help="least time between switches (s), "
                                                      "default 1")
    tau_s: float = option(0.5, parse=positive, help="gene transition time constant (s), "
                                                    "default 0.5")
    seed: int = option(0, parse=integer, help="the worlds' random key (default 0)")
    noise: float = option(0.0, parse=nonnegative,
                          help="real senses: the robot's sensor model (robot.yaml senses:, IMU "
                               "noise, latency, paw-contact dropouts) with its noise x this "
                               "scale, keyed by --seed; 0: ideal senses (default 0)")
    robot: str = robot_field()


@_frozen
class SwitchClipOptions(Frames, SwitchOptions):
    """`steer switch-clip`: a clip (GIF/WebP/MP4) of one switching run."""

    out: str | None = option(None, parse=text, required=True,
                             help="the clip: .webp, .gif or .mp4 (MP4 needs ffmpeg)")
    world: int = option(0, parse=integer, help="which of the study's worlds, 0-based (default 0)")


@_frozen
class CostOptions:
    """`steer cost`: a chunk's cost against the open-loop rollout."""

    n: int = option(32, parse=count, help="gaits in the batch, 1..4096 (default 32)")
    seconds: float = seconds_field(4.0)
    repeat: int = option(3, parse=count, help="timed repeats, the best of each kept (default 3)")


@_frozen
class EvolveOptions:
    """`steer evolve`: evolve the switching supervisor over changing-floor worlds, then compare
    it on held-out worlds."""

    gaits: tuple | None = option(None, parse=genomes, metavar="G1;G2;...",
                                 help="the pool of gaits it may switch among, separated by ';' "
                                      f"(default: the fast amble {AMBLE_GENOME} and the slow "
                                      f"crawl {STEER_GENOME})")
    gaits_from: str | None = option(None, parse=text, metavar="RUN",
                                    help="also pool a run's best gaits (RUN/results.csv) that "
                                         "walk faster than 10 mm/s, fastest first")
    families: tuple = option(("crawl",), parse=distinct_families, metavar="F,F,...",
                             help="every pool genome in each of these gait families (the "
                                  "supervisor then switches families too, phases re-locking; "
                                  "the loop starts on the first), comma-separated, no repeats "
                                  "(default crawl)")
    start_on: str = option("first", choices=START_ON,
                           help="with several families, where each run starts: on the first "
                                "family (default) or on the supervisor's fast gait's family "
                                "(no re-lock into it at the start)")
    combine: str = option("sum", choices=COMBINE_RULES,
                          help="how the supervisor's alarm combines its signals: one weighted "
                               "sum (default), or any: each signal filtered on its own against "
                               "its own threshold up / w (docs/closed-loop.md)")
    algorithm: str = option("nsga2", choices=lambda: opt_registry.names(steer=True),
                            help="the optimiser (opt/optimizer.py's registry), default nsga2")
    population: int = option(24, parse=int_in(2, 4096), help="candidate supervisors per "
                                                             "generation, 2..4096 (default 24)")
    generations: int = option(15, parse=count, help="generations, 1..4096 (default 15)")
    train_worlds: int = option(12, parse=count, help="training worlds per generation (new "
                                                     "every generation), default 12")
    validation_worlds: int = option(32, parse=count, help="worlds the final population is "
                                                          "chosen on, default 32")
    test_worlds: int = option(64, parse=count, help="held-out worlds of the comparison, "
                                                    "default 64")
    seconds: float = seconds_field(checks.DEFAULT_SECONDS)
    tau_s: float = option(0.5, parse=positive, help="the tilt switcher's gene transition time "
                                                    "constant (s), default 0.5")
    no_probe: bool = option(False, help="without the chest distance probe (its signal reads 0)")
    floor_sides: float = option(0.0, parse=nonnegative, metavar="M",
                                help="flat shoulders this wide (m) beside the changing floors' "
                                     "1 m wide field, so a robot that turns off it walks on "
                                     "instead of off a 60 mm ledge (default 0: the ledge, the "
                                     "studies before 2026-12-22)")
    probe_rate: bool = option(False, help="a seventh signal, the chest probe's rate of change "
                                          "(the floor ahead broken: rough, not a slope), its "
                                          "weight a 14th gene (default: the six signals)")
    seed: int = option(0, parse=integer, help="the optimiser's random key (default 0)")
    out: str = option("runs/evolve", parse=text, metavar="DIR",
                      help="where supervisor.json, front.csv, heldout.json and front.png go "
                           "(default runs/evolve)")
    force: bool = option(False, help="overwrite an existing supervisor.json (as `steer "
                                     "--force`)")
    noise: float = option(0.0, parse=nonnegative,
                          help="real senses in the search and validation: the robot's sensor "
                               "model (robot.yaml senses:) with its noise x this scale, keyed "
                               "by --seed; 0: ideal senses (default 0)")
    test_noise: float | None = option(None, parse=nonnegative,
                                      help="the held-out comparison's noise scale (default: "
                                           "--noise): 0 tests a supervisor evolved under noise "
                                           "without it, and the reverse")
    # --- selection (issue 42, loop/selection.py): off by default, today's search unchanged
    crn: bool = option(False, help="common random numbers: the same training worlds every "
                                   "generation, so the survivors' stored scores and the "
                                   "children's come from the same worlds (default: new worlds "
                                   "every generation)")
    reeval_elite: int = option(0, parse=int_in(0, 4096), metavar="K",
                               help="keep the k best candidates so far, re-scored on "
                                    "--train-worlds fresh worlds every generation (running "
                                    "means), and choose on validation among them and the final "
                                    "population (default 0: off)")
    screen_worlds: int = option(0, parse=int_in(0, 4096), metavar="N",
                                help="before the search, score each pool gait alone on N "
                                     "screening worlds (a seed of their own) and keep only the "
                                     "pool's own front: the gaits on the (distance, falls) "
                                     "front over all N worlds or over one kind of floor "
                                     "(default 0: the whole pool)")
    choose: str = option("falls", choices=CHOOSE_RULES,
                         help="the final choice on the validation worlds: falls, the fewest "
                              "falls then the longest distance (default); safest, the longest "
                              "distance among those that fall no more often than the pool's "
                              "safest gait alone on the same worlds (else the fewest falls)")
    robot: str = robot_field()


@_frozen
class EvolveClipOptions(Frames):
    """`steer evolve-clip`: a clip (GIF/WebP/MP4) and a side view of the evolved supervisor in
    one held-out world."""

    supervisor: str | None = option(None, parse=text, required=True, metavar="FILE",
                                    help="supervisor.json written by `steer evolve`")
    world: int = option(0, parse=integer, help="which held-out changing-floor world, 0-based "
                                               "(default 0)")
    test_worlds: int = option(64, parse=count, help="the held-out set's size, as in `steer "
                                                    "evolve` (default 64)")
    seconds: float = seconds_field(checks.DEFAULT_SECONDS)
    out: str | None = option(None, parse=text, required=True,
                             help="the clip: .webp, .gif or .mp4 (MP4 needs ffmpeg)")
    png: str | None = png_field("the side view")


@_frozen
class FamiliesOptions(Frames):
    """`steer families`: phase-continuous switches across gait families (crawl -> trot ->
    crawl), the CPG re-locking its phases."""

    genome: tuple = genome_field(STEER_GENOME, "the slow crawl")
    families: tuple = option(("crawl", "trot", "crawl"), parse=families, metavar="F,F,...",
                             help=f"each segment's gait family, one of "
                                  f"{', '.join(gaits_lib.NAMES)}, comma-separated; the first is "
                                  "the start (default crawl,trot,crawl)")
    segment_s: tuple = option((4.0, 6.0, 6.0), parse=numbers(lambda v: v > 0, "each must be > 0"),
                              metavar="S,S,...", help="each segment's duration (s), one per "
                                                      "family (default 4,6,6)")
    w_sw: tuple | None = option(None, metavar="W,W,...",
                                parse=numbers(lambda v: 1 <= v <= 12, "swing frequencies must "
                                              "be in [1, 12] rad/s"),
                                help="swing frequencies (rad/s, 1..12) run side by side, one "
                                     "robot each (default: the genome's)")
    tau_s: float = option(0.5, parse=positive, help="transition time constant of the genes, "
                                                    "lags and duty (s), default 0.5")
    relock_gains: tuple = option((1.0,), parse=numbers(lambda v: v > 0, "each must be > 0"),
                                 metavar="G,G,...",
                                 help="re-locking aid: the coupling x G for --relock-s after "
                                      "each switch, one run per value, comma-separated (1 = "
                                      "off; default 1)")
    relock_s: float = option(1.5, parse=positive, help="how long the aid lasts after a switch "
                                                       "(s), default 1.5")
    tol: float = option(0.05, parse=positive, help="locked: every leg's lift-off lag within "
                                                   "this of the family's (periods), default 0.05")
    png: str | None = png_field("a plot of the phase lags over time")
    clip: str | None = option(None, parse=text, metavar="FILE",
                              help="also write a clip (.webp, .gif or .mp4) of the first robot's "
                                   "run (the first --w-sw, the first --relock-gains), the family "
                                   "and lags on it")


@_frozen
class TurnOptions:
    """`steer turn`: optimise turning gaits per family (NSGA-II over turn rate and path speed;
    the chosen gait: the best turner at or above --speed-mm-s)."""

    family: tuple = option(("crawl", "walk", "trot"), parse=distinct_families, metavar="F,F,...",
                           help=f"gait families, comma-separated, of {','.join(gaits_lib.NAMES)}"
                                " (default crawl,walk,trot)")
    speed_mm_s: float = option(50.0, parse=nonnegative,
                               help="least path speed of the chosen gait (mm/s, the COM's speed "
                                    "along its own track), default 50")
    population: int = option(16, parse=int_in(2, 4096), help="NSGA-II population, 2..4096 "
                                                             "(default 16)")
    generations: int = option(10, parse=int_in(1, 10**4), help="generations, 1..10000 "
                                                               "(default 10)")
    seconds: float = seconds_field(6.0)
    seed: int = option(0, parse=integer, help="the search's random key (default 0)")
    straight: tuple = option(tuple(float(x) for x in STEER_GENOME.split(",")), parse=genome,
                             metavar="G", help="the straight gait the turning gaits are "
                             "measured against (and blended with by `course`), A_FL,A_HL,K_FL,"
                             "K_HL,O_FL,O_HL,w_sw (degrees x6, rad/s) (default: the slow "
                             f"crawl, {STEER_GENOME})")
    curvature: bool = option(False, help="a third objective: the weaker turn over the larger "
                                         "path speed (1/m), so the search keeps tight turners "
                                         "(default: turn rate and speed only)")
    choose: str = option("rate", choices=("rate", "radius"),
                         help="the chosen gait at or above --speed-mm-s: the largest turn rate "
                              "(default) or the smallest turning radius")
    out: str = option("runs/turning.json", parse=text,
                      help="the result file, JSON (default runs/turning.json; --force to "
                           "overwrite)")
    gain: float = gain_field()
    # issue 42, turning that holds (docs/closed-loop.md, "Turning that holds"):
    blend_u: tuple = option((1.0,), metavar="U,U,...",
                            parse=numbers(lambda v: 0 < v <= 1, "each must be in (0, 1]"),
                            help="blend levels u in (0, 1] each candidate is scored at, with "
                                 "their mirrors -u (the course's blend: genome straight + u "
                                 "(turning - straight), steer u s); the turn objective is the "
                                 "weakest turn / u over them, so the chosen gait turns along "
                                 "the whole blend (default 1: the turning gait at +-s only; "
                                 "e.g. 0.25,0.5,0.75,1)")
    seeds: int = option(1, parse=int_in(1, 64),
                        help="searches with seeds seed .. seed + seeds - 1, the chosen gait's "
                             "turn rate and path speed reported over them (mean, spread), "
                             "1..64 (default 1)")
    robot: str = robot_field()


@_frozen
class CourseOptions(Frames, Guidance):
    """`steer course`: follow the square or the waypoint course, before (the straight gait, PI
    steering) and after (blended straight / turning gaits)."""

    course: str = option("square", choices=("square", "waypoints"),
                         help="the 2 m square (--side-mm) or the waypoint course (default "
                              "square)")
    turning: str | None = option(None, parse=text, metavar="FILE",
                                 help="turning gaits, a `steer turn` result (needed unless "
                                      "--run before)")
    family: tuple | None = option(None, parse=distinct_families, metavar="F,F,...",
                                  help="gait families, comma-separated (default: every family "
                                       "of --turning with a chosen gait; crawl without "
                                       "--turning)")
    run: str = option("both", choices=("both", "before", "after"),
                      help="which controllers (default both, one rollout each)")
    profile: bool = option(False, help="also measure the blend held constant at u = -1..1 (6 s "
                                       "each, one batch per family): its turn rate and path "
                                       "speed")
    clip: str | None = option(None, parse=text, metavar="FILE",
                              help="also write a clip (.webp, .gif or .mp4; MP4 needs ffmpeg) "
                                   "of one family's run (after, or --run's one), to its end, "
                                   "replayed from its controls")
    fps: float = option(5.0, parse=positive, help="the clip's frames per second of simulated "
                                                  "time (default 5)")
    robot: str = robot_field()


#: `steer`'s demos: name -> (one-line help, its options record). The study each runs is
#: named in `mjx_gait/steer.py`.
DEMOS = {
    "yaw": ("yaw rate vs steering input", YawOptions),
    "heading": ("a heading step: the PI controller on the sensed yaw", HeadingOptions),
    "path": ("follow a square with the heading controller", PathOptions),
    "feedback": ("posture feedback against the amble", FeedbackOptions),
    "switch": ("gait switching on a floor that turns rough", SwitchOptions),
    "switch-clip": ("a clip (GIF/WebP/MP4) of one switching run", SwitchClipOptions),
    "evolve": ("evolve the switching supervisor over changing-floor worlds, then compare it on "
               "held-out worlds", EvolveOptions),
    "evolve-clip": ("a clip (GIF/WebP/MP4) and a side view of the evolved supervisor in one "
                    "held-out world", EvolveClipOptions),
    "families": ("phase-continuous switches across gait families (crawl -> trot -> crawl), the "
                 "CPG re-locking its phases", FamiliesOptions),
    "turn": ("optimise turning gaits per family (NSGA-II over turn rate and path speed; the "
             "chosen gait: the best turner at or above --speed-mm-s)", TurnOptions),
    "course": ("follow the square or the waypoint course, before (the straight gait, PI "
               "steering) and after (blended straight / turning gaits)", CourseOptions),
    "cost": ("a chunk's cost against the open-loop rollout", CostOptions),
}
