"""A robot.yaml read and checked without its model (:func:`parse`): every key and value that
needs no MuJoCo, refused in one line naming the file and key (:class:`RobotError`). What the
model must answer is filled in by :func:`mjx_gait.sim.robotmodel.complete`, the genome by
:mod:`mjx_gait.sim.robotgenome`; :func:`mjx_gait.sim.robot.get` does all three.
"""

from __future__ import annotations

import importlib.resources
import math
from pathlib import Path

from mjx_gait.sim import checks
from mjx_gait.sim.robotspec import (
    JOINT_SENSOR_KEYS, LEGS, SENSOR_KEYS, FallRules, GenomeSpec, Robot, RobotError, SensesSpec,
    ServoSpec)


def assets_xml(name: str) -> Path:
    """A file of `assets/` (shipped as `mjx_gait.assets`); a source checkout on `PYTHONPATH`
    without an install reads it from the folder beside the package."""
    try:
        res = importlib.resources.files("mjx_gait.assets") / name
        if res.is_file():
            return Path(str(res))
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "assets" / name


def need(ok, key, what, value):
    if not ok:
        raise RobotError(f"{key}: {what}, got {value!r}")


def number(key, v):
    need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v), key,
          "must be a number", v)
    return float(v)


def pair_of(key, v, kind=float):
    need(isinstance(v, (list, tuple)) and len(v) == 2, key, "must be a pair [hip, knee] / "
          "[lo, hi]", v)
    return tuple(number(f"{key}[{i}]", x) if kind is float else name_of(f"{key}[{i}]", x)
                 for i, x in enumerate(v))


def name_of(key, v):
    need(isinstance(v, str) and v != "", key, "must be a name", v)
    return v


def per_leg(key, raw, each):
    need(isinstance(raw, dict) and set(raw) == set(LEGS), key,
          f"must map each of {', '.join(LEGS)}", raw)
    return tuple(each(f"{key}.{leg}", raw[leg]) for leg in LEGS)


_KNOWN = ("name", "description", "mjcf", "body_length_m", "timestep_s", "joints", "actuators",
          "signs", "paws", "shins", "sensors", "imu_site", "trunk", "stand_deg",
          "stand_keyframe", "settle", "fall", "genome", "servo", "contact_webots",
          "paw_shapes", "reference", "extra_joints", "hip_span_m", "senses", "loop_gaits")
_REQUIRED = ("name", "mjcf", "joints", "paws", "fall", "genome", "body_length_m")
_FALL_KEYS = ("height_m", "tilt_deg", "min_paws_down", "few_paws_share", "body_contact",
              "knee_height_m", "trunk_clearance_m", "lying_share")
EXTRA_MODES = ("hold", "lock")
"""How robot.yaml's `extra_joints.mode` keeps the joints the CPG does not drive at their pose:
"hold", a spring-damper with their actuator's gains (the actuator removed), or "lock", a joint
equality constraint at the pose."""


def parse(path: Path) -> tuple[Robot, object]:
    """The spec of a robot.yaml without its genome (which may read the model), and the raw
    ``genome:``; every key and value checked that needs no model. What the model must answer
    (actuators, trunk, sensors, the keyframe's stand) is left empty for robotmodel.complete."""
    where = str(path)
    raw = checks.read_yaml(path, error=RobotError)
    need(isinstance(raw, dict), where, "must be a mapping of keys", raw)
    for k in raw:
        need(k in _KNOWN, f"{where}: {k}", f"unknown key (known: {', '.join(_KNOWN)})", k)
    for k in _REQUIRED:
        need(k in raw, f"{where}: {k}", "missing", None)

    def key(k):
        return f"{where}: {k}"

    need(("stand_deg" in raw) != ("stand_keyframe" in raw), key("stand_deg"),
          "give exactly one of stand_deg and stand_keyframe", None)
    mjcf = name_of(key("mjcf"), raw["mjcf"])
    xml = assets_xml(mjcf.split(":", 1)[1]) if mjcf.startswith("package:") else (
        path.parent / mjcf).resolve()
    need(xml.is_file(), key("mjcf"), "model file not found", str(xml))
    sens = raw.get("sensors") or {}
    need(isinstance(sens, dict) and set(sens) <= set(SENSOR_KEYS + JOINT_SENSOR_KEYS),
          key("sensors"), f"may map {', '.join(SENSOR_KEYS + JOINT_SENSOR_KEYS)} (the others "
          "are added to the model)", sens)
    sensors = {}
    for k in SENSOR_KEYS + JOINT_SENSOR_KEYS:
        if k not in sens:
            continue
        v = sens[k]
        if k in ("paw_pos", "touch"):
            sensors[k] = per_leg(key(f"sensors.{k}"), v, name_of)
        elif k in JOINT_SENSOR_KEYS:
            need(isinstance(v, list) and len(v) == 8, key(f"sensors.{k}"),
                  "must list 8 sensor names, in actuator order", v)
            sensors[k] = tuple(name_of(key(f"sensors.{k}"), n) for n in v)
        else:
            sensors[k] = (name_of(key(f"sensors.{k}"), v),)
    if "stand_deg" in raw:
        stand = raw["stand_deg"]
        need(isinstance(stand, dict) and set(stand) == {"fore", "hind"}, key("stand_deg"),
              "must map fore and hind to [hip, knee]", stand)
        stand_deg = (pair_of(key("stand_deg.fore"), stand["fore"]),
                     pair_of(key("stand_deg.hind"), stand["hind"]))
    else:
        stand_deg = ()
    settle = raw.get("settle", {}) or {}
    fall = fall_rules(key("fall"), raw["fall"])
    servo = raw.get("servo") or {}
    need(isinstance(servo, dict), key("servo"), "must be a mapping", servo)
    for k in servo:
        need(k in ("p", "max_velocity", "max_torque", "track_kp", "track_kv"),
              key(f"servo.{k}"), "unknown key (known: p, max_velocity, max_torque, track_kp, "
              "track_kv)", k)

    def per_joint(k, v):
        return (number(k, v),) * 2 if isinstance(v, (int, float)) else pair_of(k, v)

    cw = raw.get("contact_webots", {"soft_cfm": 0.001, "soft_erp": 0.2,
                                    "basic_timestep_s": 0.032})
    shapes = raw.get("paw_shapes", {}) or {}
    paw_shapes = {}
    for pair in ("fore", "hind"):
        rows = []
        for i, s in enumerate(shapes.get(pair, []) or []):
            k = key(f"paw_shapes.{pair}[{i}]")
            need(isinstance(s, dict) and s.get("type") in ("sphere", "box", "cylinder"), k,
                  "must have type sphere, box or cylinder", s)
            rows.append((s["type"], tuple(float(x) for x in s["size"]),
                         tuple(float(x) for x in s["pos"]),
                         None if s.get("pitch") is None else float(s["pitch"])))
        paw_shapes[pair] = tuple(rows)
    joints = per_leg(key("joints"), raw["joints"], lambda k, v: pair_of(k, v, str))
    signs = per_leg(key("signs"), raw.get("signs") or {leg: [1, 1] for leg in LEGS}, pair_of)
    for leg, s in zip(LEGS, signs):
        need(all(x in (1.0, -1.0) for x in s), key(f"signs.{leg}"), "must be +1 or -1", s)
    extra = raw.get("extra_joints") or {}
    need(isinstance(extra, dict) and set(extra) <= {"mode", "pose_deg"}, key("extra_joints"),
          "may map mode (hold or lock) and pose_deg ({joint: degrees})", extra)
    mode = extra.get("mode", "hold")
    need(mode in EXTRA_MODES, key("extra_joints.mode"), f"must be one of "
          f"{', '.join(EXTRA_MODES)}", mode)
    pose = extra.get("pose_deg") or {}
    need(isinstance(pose, dict), key("extra_joints.pose_deg"), "must map joint names to "
          "degrees", pose)
    robot = Robot(
        name=name_of(key("name"), raw["name"]),
        description=str(raw.get("description", "")),
        xml_path=xml,
        joints=joints,
        actuators=(per_leg(key("actuators"), raw["actuators"], lambda k, v: pair_of(k, v, str))
                   if "actuators" in raw else ()),
        signs=signs,
        paw_geoms=per_leg(key("paws"), raw["paws"], name_of),
        shin_bodies=per_leg(key("shins"), raw["shins"], name_of) if "shins" in raw else (),
        sensors=sensors,
        imu_site=name_of(key("imu_site"), raw["imu_site"]) if "imu_site" in raw else "",
        trunk_body=name_of(key("trunk"), raw["trunk"]) if "trunk" in raw else "",
        stand_deg=stand_deg,
        stand_keyframe=(name_of(key("stand_keyframe"), raw["stand_keyframe"])
                        if "stand_keyframe" in raw else None),
        ramp_s=number(key("settle.ramp_s"), settle.get("ramp_s", 0.5)),
        hold_s=number(key("settle.hold_s"), settle.get("hold_s", 0.25)),
        fall=fall,
        timestep_s=(None if raw.get("timestep_s") is None
                    else number(key("timestep_s"), raw["timestep_s"])),
        body_length_m=number(key("body_length_m"), raw["body_length_m"]),
        genome=GenomeSpec(lower=(), upper=()),  # filled in below (joint_limits reads the model)
        # what the spec leaves out is the model's (robotmodel.complete): NaN until then
        servo=ServoSpec(
            p=number(key("servo.p"), servo.get("p", DEFAULT_SERVO_P)),
            max_velocity=per_joint(key("servo.max_velocity"),
                                   servo.get("max_velocity", DEFAULT_MAX_VELOCITY)),
            max_torque=(per_joint(key("servo.max_torque"), servo["max_torque"])
                        if "max_torque" in servo else (math.nan, math.nan)),
            track_kp=number(key("servo.track_kp"), servo["track_kp"]) if "track_kp" in servo
            else math.nan,
            track_kv=number(key("servo.track_kv"), servo["track_kv"]) if "track_kv" in servo
            else math.nan),
        contact_webots=tuple(number(key(f"contact_webots.{k}"), cw[k])
                             for k in ("soft_cfm", "soft_erp", "basic_timestep_s")),
        paw_shapes=paw_shapes,
        reference=reference(key("reference"), raw.get("reference")),
        extra_joints=tuple((name_of(key("extra_joints.pose_deg"), j),
                            math.radians(number(key(f"extra_joints.pose_deg.{j}"), v)))
                           for j, v in pose.items()),
        extra_mode=mode,
        hip_span_m=(None if raw.get("hip_span_m") is None
                    else number(key("hip_span_m"), raw["hip_span_m"])),
        senses=None if raw.get("senses") is None else senses_spec(key("senses"), raw["senses"]),
        loop_gaits=loop_gaits(key("loop_gaits"), raw.get("loop_gaits")),
    )
    need(robot.body_length_m > 0, key("body_length_m"), "must be > 0", robot.body_length_m)
    if any(paw_shapes.values()):
        need(len(robot.shin_bodies) == 4, key("shins"), "paw_shapes need the shin bodies", None)
    return robot, raw["genome"]


#: What robot.yaml's `servo:` defaults to (`physics.servo: webots`'s rate limit) where it
#: gives none: P 20 /s and 20 rad/s, a fast servo that the model's own gains track; the gains
#: and the torque cap default to the model's actuators' (robotmodel.complete).
DEFAULT_SERVO_P = 20.0
DEFAULT_MAX_VELOCITY = 20.0


def fall_rules(key, raw) -> FallRules:
    need(isinstance(raw, dict) and {"height_m", "tilt_deg"} <= set(raw) <= set(_FALL_KEYS),
          key, f"must map height_m and tilt_deg (optional: {', '.join(_FALL_KEYS[2:])})", raw)
    f = FallRules(height_m=number(f"{key}.height_m", raw["height_m"]),
                  tilt_deg=number(f"{key}.tilt_deg", raw["tilt_deg"]),
                  min_paws_down=int(number(f"{key}.min_paws_down", raw.get("min_paws_down", 0))),
                  few_paws_share=number(f"{key}.few_paws_share", raw.get("few_paws_share", 0.5)),
                  knee_height_m=number(f"{key}.knee_height_m", raw.get("knee_height_m", 0.0)),
                  trunk_clearance_m=(None if raw.get("trunk_clearance_m") is None else number(
                      f"{key}.trunk_clearance_m", raw["trunk_clearance_m"])),
                  lying_share=number(f"{key}.lying_share", raw.get("lying_share", 0.2)),
                  body_contact=raw.get("body_contact", False))
    need(isinstance(f.body_contact, bool), f"{key}.body_contact", "must be true or false",
          f.body_contact)
    need(f.height_m >= 0, f"{key}.height_m", "must be >= 0", f.height_m)
    need(0 <= f.min_paws_down <= 4, f"{key}.min_paws_down", "must be 0..4", f.min_paws_down)
    for k in ("few_paws_share", "lying_share"):
        need(0 <= getattr(f, k) < 1, f"{key}.{k}", "must be in [0, 1)", getattr(f, k))
    need(f.knee_height_m >= 0, f"{key}.knee_height_m", "must be >= 0", f.knee_height_m)
    return f


def reference(key, raw) -> tuple:
    """robot.yaml's `reference: {objective: value}` (values in the objective's reported unit),
    as sorted (name, value) pairs; none: ()."""
    if raw is None:
        return ()
    need(isinstance(raw, dict) and raw, key, "must map objective names to numbers", raw)
    return tuple(sorted((name_of(key, k), number(f"{key}.{k}", v)) for k, v in raw.items()))


def loop_gaits(key, raw) -> tuple:
    """robot.yaml's `loop_gaits:` (docs/robots.md): the closed-loop studies' default gaits, a
    list of at least two genomes (7 numbers each: A_FL, A_HL, K_FL, K_HL, O_FL, O_HL degrees,
    w_sw rad/s), fastest first; none: () (the loop derives two from the gene window)."""
    if raw is None:
        return ()
    need(isinstance(raw, list) and len(raw) >= 2, key, "must list at least two genomes "
         "(7 numbers each), fastest first", raw)
    out = []
    for i, g in enumerate(raw):
        need(isinstance(g, list) and len(g) == 7, f"{key}[{i}]", "must be a genome of 7 "
             "numbers (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw)", g)
        out.append(tuple(number(f"{key}[{i}][{j}]", v) for j, v in enumerate(g)))
    return tuple(out)


_SENSES_KEYS = ("accelerometer_noise_density", "gyro_noise_density", "latency_samples",
                "contact_dropout", "dropout_mode", "source")


def senses_spec(key, raw) -> SensesSpec:
    """robot.yaml's `senses:` (docs/robots.md): accelerometer_noise_density ((m/s^2)/sqrt(Hz)),
    gyro_noise_density ((deg/s)/sqrt(Hz)), latency_samples (0..2), contact_dropout (a
    probability per paw and sample), dropout_mode (miss or flip), source (text); each optional,
    0 / miss / "" when left out."""
    need(isinstance(raw, dict) and set(raw) <= set(_SENSES_KEYS), key,
         f"may map {', '.join(_SENSES_KEYS)}", raw)
    acc = number(f"{key}.accelerometer_noise_density", raw.get("accelerometer_noise_density", 0))
    gyro = number(f"{key}.gyro_noise_density", raw.get("gyro_noise_density", 0))
    need(acc >= 0, f"{key}.accelerometer_noise_density", "must be >= 0", acc)
    need(gyro >= 0, f"{key}.gyro_noise_density", "must be >= 0", gyro)
    lat = raw.get("latency_samples", 0)
    need(isinstance(lat, int) and not isinstance(lat, bool) and 0 <= lat <= 2,
         f"{key}.latency_samples", "must be 0, 1 or 2", lat)
    p = number(f"{key}.contact_dropout", raw.get("contact_dropout", 0))
    need(0 <= p <= 1, f"{key}.contact_dropout", "must be in [0, 1]", p)
    mode = raw.get("dropout_mode", "miss")
    need(mode in ("miss", "flip"), f"{key}.dropout_mode", "must be miss or flip", mode)
    return SensesSpec(acc_density=acc, gyro_density=gyro, latency=lat, dropout=p,
                      dropout_mode=mode, source=str(raw.get("source", "")))
