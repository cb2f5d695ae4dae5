"""tomlio.dumps writes TOML that config.load reads back as the same Config, every value of it.

Generated Configs vary every field of every config dataclass (the generator refuses to run
when a dataclass has a field it does not draw), within what config.validate accepts: floats
up to the accepted limits and as small as 5e-324, ints, bools, strings with newlines, quotes,
backslashes, tabs, control characters and non-ASCII, and tables such as robot.actuators whose
names hold dots, dashes and slashes (a name has config.NAME_RULE: any other is refused at input,
test_hostile_names_are_refused_naming_the_field).  Unset (None) keys become comments under their own table's
header and stay unset.

The loader lays the file over its preset, and a table of tables ([robot.drives.NAME]) merges with
the preset's entry of that name and keeps the preset's entries the file does not name: a user's
drive table adds drives and changes figures, it does not delete the built-in "hip" and "knee"
drives that the built-in joints name.  TOML has no null, so two things a Config built in Python
may hold cannot be written: an entry of the preset's robot.drives left out, and None where the
preset's value (the same key of the merged entry, robot.hip.drive of the default preset) is set.
The generator draws what TOML can say and the round trip is the identity on it; what it cannot say
loads back as the preset's (test_a_drive_table_merges_with_the_presets_entries).
"""
from __future__ import annotations

import dataclasses
import math
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from gaitopt import config as C
from gaitopt import tomlio
from gaitopt.cli import main
from gaitopt.methods import METHOD_NAMES
from gaitopt.costs import COST_NAMES

TRICKY = list('\n\r\t"\'\\. []={}#,:éß€😀') + ["\x00", "\x08", "\x0c", "\x1f", "\x7f", "\x85", "\u2028",
                                                 "\u2029", "\ufeff"]
TEXT = st.text(st.one_of(st.sampled_from(TRICKY), st.characters(codec="utf-8")), max_size=10)
NAMES = st.one_of(st.from_regex(C.NAME_PATTERN, fullmatch=True).filter(lambda n: len(n) <= C.MAX_NAME),
                  st.sampled_from(["hip.v2.1", "a.b", "ns/knee", "-", "knee", "."]))
ANY_FLOAT = st.floats(allow_nan=False, allow_infinity=False)


def _floats(lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False):
    return st.floats(min_value=lo, max_value=hi, exclude_min=open_lo, exclude_max=open_hi,
                     allow_nan=False, allow_infinity=False)


def _limited(name: str):
    """A value that config._bounded accepts for a field called ``name``: lo < v <= hi."""
    lo, hi, _ = C.LIMITS[name]
    return _floats(lo, hi, open_lo=True)


POSITIVE = _floats(0.0, math.inf, open_lo=True)          # 5e-324 up to 1.8e308


def _optional(strategy, keep: bool = False):
    """None or a value; a value only with ``keep`` (the preset's value there is set: None would
    be a comment line, and the loader would keep the preset's value)."""
    return strategy if keep else st.none() | strategy


def _set_in(base, name: str) -> bool:
    """Whether ``base`` (the preset's dataclass the table is merged over, or None) sets ``name``."""
    return base is not None and getattr(base, name) is not None


def _check_covers(cls, kwargs: dict) -> dict:
    assert set(kwargs) == {f.name for f in dataclasses.fields(cls)}, \
        f"the generator does not draw every field of {cls.__name__}: update it"
    return kwargs


def _pair(draw, lo: float, hi: float, *, open_ends: bool = False) -> tuple[float, float]:
    """Two floats lo <= a < b <= hi (both ends open with ``open_ends``)."""
    a, b = (draw(_floats(lo, hi, open_lo=open_ends, open_hi=open_ends)) for _ in range(2))
    assume(a != b)
    return min(a, b), max(a, b)


@st.composite
def links(draw):
    length = draw(_limited("length"))
    return C.Link(**_check_covers(C.Link, dict(
        length=length, mass=draw(_limited("mass")),
        com=draw(_optional(_floats(0.0, length))), inertia=draw(_optional(_limited("inertia"))))))


@st.composite
def drives(draw, base: C.Drive | None = None):
    """A Drive; ``base``: the preset's entry of the same name, which the loader merges it over."""
    ratio = draw(_floats(1e-2, 1e3))
    bounded = _set_in(base, "gear_ratio_min") or _set_in(base, "gear_ratio_max") or draw(st.booleans())
    peak = draw(_optional(_limited("peak_current"), _set_in(base, "peak_current")))
    cont = draw(_optional(_floats(0.0, peak if peak is not None else 1e4, open_lo=True),
                          _set_in(base, "continuous_current")))

    def zero_to(hi):
        return _floats(0.0, hi)
    return C.Drive(**_check_covers(C.Drive, dict(
        torque_constant=draw(_limited("torque_constant")), resistance=draw(_limited("resistance")),
        inductance=draw(zero_to(10.0)), rotor_inertia=draw(zero_to(1.0)),
        voltage=draw(_optional(_limited("voltage"), _set_in(base, "voltage"))), peak_current=peak,
        continuous_current=cont, mass=draw(zero_to(1e4)), gear_ratio=ratio,
        gear_efficiency=draw(_floats(0.0, 1.0, open_lo=True)),
        coulomb_friction=draw(zero_to(1e4)), viscous_friction=draw(zero_to(1e4)),
        regeneration_efficiency=draw(zero_to(1.0)),
        torque_rate_limit=draw(_optional(_limited("torque_rate_limit"), _set_in(base, "torque_rate_limit"))),
        gear_ratio_min=ratio * draw(_floats(0.1, 1.0)) if bounded else None,
        gear_ratio_max=ratio * draw(_floats(1.0, 10.0)) if bounded else None,
        source=draw(TEXT))))


@st.composite
def actuators(draw, min_lower: float = -C.JOINT_RANGE, drive_names=(), limits: bool = True,
              base: C.Actuator | None = None):
    """An Actuator naming one of ``drive_names`` or none; ``base``: the preset's (robot.hip,
    robot.knee), whose set keys stay set (the default preset's hip names the drive "hip")."""
    lower, upper = _pair(draw, min_lower, C.JOINT_RANGE)
    given = limits or draw(st.booleans())
    drive = draw(_optional(st.sampled_from(list(drive_names)), _set_in(base, "drive"))) if drive_names else None
    return C.Actuator(**_check_covers(C.Actuator, dict(
        lower=lower if given else None, upper=upper if given else None,
        torque_limit=draw(_limited("torque_limit")) if given else None,
        speed_limit=draw(_limited("speed_limit")) if given else None, drive=drive,
        resistance=draw(_optional(_limited("resistance"), _set_in(base, "resistance"))),
        torque_constant=draw(_optional(_limited("torque_constant"), _set_in(base, "torque_constant"))),
        gear_ratio=None if drive is not None else draw(_optional(_limited("gear_ratio"), _set_in(base, "gear_ratio"))),
        torque_rate_limit=draw(_optional(_limited("torque_rate_limit"), _set_in(base, "torque_rate_limit"))),
        spring_stiffness=draw(_floats(0.0, C.LIMITS["spring_stiffness"][1])),
        spring_rest_angle=draw(_floats(-C.JOINT_RANGE, C.JOINT_RANGE)))))


@st.composite
def soles(draw):
    """No sole (point feet) or a valid one: heel x ≤ 0 ≤ toe x, at least 1 mm long (config.Sole)."""
    if not draw(st.booleans()):
        return C.Sole()
    hx, tx = draw(_floats(-0.5, 0.0)), draw(_floats(0.0, 0.5))
    assume(math.hypot(tx - hx, 0.0) >= 2e-3)
    return C.Sole(heel=[hx, draw(_floats(-0.2, 0.2))], toe=[tx, draw(_floats(-0.2, 0.2))],
                  width=draw(_optional(_floats(1e-3, 2.0))), yaw_friction=draw(_floats(0.0, 2.0)))


@st.composite
def configs(draw):
    urdf = draw(_optional(TEXT))
    joint_limits = draw(st.booleans())
    knee_lower_min = 0.0 if not urdf and joint_limits else -C.JOINT_RANGE   # no hyperextension
    preset = draw(st.sampled_from(C.PRESETS))
    base = C.preset(preset).robot                 # what the loader lays the file over
    # the preset's drives first (the loader keeps them, in their order), then new ones
    drive_table = {name: draw(drives(d)) for name, d in base.drives.items()}
    drive_table.update(draw(st.dictionaries(NAMES.filter(lambda n: n not in base.drives), drives(), max_size=3)))
    names = tuple(drive_table)
    robot = C.Robot(**_check_covers(C.Robot, dict(
        torso=draw(links()), thigh=draw(links()), shin=draw(links()),
        hip=draw(actuators(drive_names=names, base=base.hip)),
        knee=draw(actuators(knee_lower_min, drive_names=names, base=base.knee)),
        hip_width=draw(_floats(0.0, C.LIMITS["hip_width"][1])), gravity=draw(_limited("gravity")),
        urdf=urdf, feet=draw(_optional(st.lists(NAMES, min_size=2, max_size=2, unique=True))),
        lock=draw(st.dictionaries(NAMES, _floats(-C.JOINT_RANGE, C.JOINT_RANGE), max_size=3)),
        joint_types=draw(st.dictionaries(NAMES, NAMES, max_size=3)),
        actuators=draw(st.dictionaries(NAMES, actuators(drive_names=names, limits=False), max_size=3)),
        drives=drive_table,
        mirror=draw(st.dictionaries(NAMES, NAMES, max_size=3)), legs_only=draw(st.booleans()),
        base=(base_kind := draw(st.sampled_from(["planar", "floating"]))),
        lateral=draw(st.sampled_from(["free", "guided"])) if base_kind == "floating" else "free",
        sole=draw(soles()))))

    kind = draw(st.sampled_from(["run", "walk"]))
    alpha_min, alpha_max = sorted(draw(_floats(0.0, 1.0, open_lo=True, open_hi=True)) for _ in range(2))
    longest = C.LIMITS["step_length"][1]
    if not urdf and kind == "run":              # the shortest stance must be within the legs' reach
        longest = min(longest, 2 * robot.leg_length * 0.95 / alpha_min)
    step_length = draw(_floats(0.0, longest, open_lo=True))
    while alpha_min * step_length > 2 * robot.leg_length * 0.95 and not urdf and kind == "run":
        step_length = math.nextafter(step_length, 0.0)  # rounding of the product
    period_min, period_max = _pair(draw, *C.LIMITS["step_period_min"][:2])
    assume(period_min > C.LIMITS["step_period_min"][0])       # lo < v: the lower end is open
    width_max = draw(_floats(0.0, 2.0, open_lo=True))
    width = draw(_optional(_floats(0.0, width_max))) if robot.base == "floating" and robot.lateral == "free" else None
    double_support = kind == "walk" and draw(st.booleans())
    # a phase table of one's own (written as [gait.phases.NAME] tables, their order kept), or none
    phases = {} if double_support or not draw(st.booleans()) else {
        "down": C.PhaseSpec(["left_foot"], duration_min=draw(_floats(0.05, 0.5)), duration_max=0.9),
        "air": C.PhaseSpec([], intervals=draw(st.none() | st.integers(1, 40)))}
    gait = C.Gait(**_check_covers(C.Gait, dict(
        kind=kind, step_length=step_length, step_period=draw(_limited("step_period")),
        alpha_min=alpha_min, alpha_max=alpha_max, stride=draw(st.sampled_from(["fixed", "optimal"])),
        step_period_min=period_min, step_period_max=period_max, step_width=width, step_width_max=width_max,
        double_support=double_support, phases=phases)))

    cost = C.Cost(**_check_covers(C.Cost, dict(
        name=draw(st.sampled_from(COST_NAMES)), regeneration=draw(st.booleans()),
        regularization=draw(_floats(0.0, C.LIMITS["regularization"][1])))))

    pitch_min, pitch_max = _pair(draw, -math.pi / 2, math.pi / 2, open_ends=True)
    swing_top = math.inf if urdf else robot.leg_length
    constraints = C.Constraints(**_check_covers(C.Constraints, dict(
        unilateral=draw(st.booleans()), friction=draw(st.booleans()), mu=draw(_limited("mu")),
        clearance=draw(st.booleans()), swing_height=draw(_floats(0.0, swing_top, open_hi=True)),
        joint_limits=joint_limits, torque_limits=draw(st.booleans()), speed_limits=draw(st.booleans()),
        speed_between_points=draw(st.booleans()),
        clearance_between_points=draw(st.booleans()),
        torque_continuity=draw(st.booleans()), max_torque_rate=draw(_optional(_limited("max_torque_rate"))),
        takeoff_ramp=draw(st.booleans()), max_normal_force_rate=draw(_limited("max_normal_force_rate")),
        pitch_limits=draw(st.booleans()), pitch_min=pitch_min, pitch_max=pitch_max,
        soft_landing=draw(st.booleans()), touchdown_forward_speed=draw(_floats(0.0, 100.0)),
        touchdown_down_speed=draw(_floats(0.0, 100.0)), drive_limits=draw(st.booleans()))))

    name = draw(st.sampled_from(METHOD_NAMES))
    allowed = ["guess"] + [c for c in COST_NAMES if c != cost.name]
    starts = draw(_optional(st.lists(st.sampled_from(allowed), min_size=1, unique=True))) \
        if name == "collocation" else None
    if name != "collocation" or robot.lateral == "guided":  # flat feet: collocation only
        robot = dataclasses.replace(robot, sole=C.Sole())
    elif robot.base == "floating" and robot.sole.flat:         # in 3-D: level, with a width
        sole = robot.sole
        robot = dataclasses.replace(robot, sole=dataclasses.replace(
            sole, toe=[sole.toe[0], sole.heel[1]], width=sole.width or 0.1))
    intervals = _optional(st.integers(4, C.MAX_INTERVALS))
    solver = C.Solver(**_check_covers(C.Solver, dict(
        name=name, intervals_stance=draw(intervals), intervals_flight=draw(intervals),
        max_iter=draw(st.integers(1, C.MAX_ITER)), max_time=draw(_optional(_limited("max_time"))),
        tol=draw(_limited("tol")), linear_solver=draw(st.sampled_from(["mumps", "spral"])),
        hessian_shift=draw(st.sampled_from(["ipopt", "carry"])), kkt_split=draw(st.booleans()),
        starts=starts, jit=draw(st.booleans()), screen_drive_limits=draw(st.booleans()),
        mesh_grading=draw(st.floats(0.05, 1.0)) if name == "collocation" else 1.0,
        verify_state_tol=draw(POSITIVE),
        verify_open_loop_tol=draw(POSITIVE), verify_window=draw(POSITIVE),
        verify_power_tol=draw(POSITIVE), verify_cost_gap_tol=draw(POSITIVE))))

    stiffness_max = draw(_limited("spring_stiffness_max"))
    spring_types = draw(st.lists(NAMES if urdf else st.sampled_from(["hip", "knee"]), unique=True, max_size=2))
    table = robot.actuators if urdf else {"hip": robot.hip, "knee": robot.knee}
    sprung = bool(spring_types) and all(t not in table or table[t].spring_stiffness <= stiffness_max
                                        for t in spring_types)
    variables = ["gear_ratio"] + (["springs"] if sprung else [])
    design = C.Design(**_check_covers(C.Design, dict(
        optimize=draw(st.lists(st.sampled_from(variables), unique=True)) if name == "collocation" else [],
        spring_types=spring_types, spring_stiffness_max=stiffness_max)))

    if name != "collocation":                           # an optimal stride is the collocation's only
        gait = dataclasses.replace(gait, stride="fixed")
    return C.Config(**_check_covers(C.Config, dict(     # Config validates itself
        preset=preset, robot=robot, gait=gait, cost=cost,
        constraints=constraints, solver=solver, design=design)))


def _leaves(obj, path=()):
    """(dotted path, value) of every field of a dataclass tree, dicts of dataclasses included."""
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        where = path + (f.name,)
        if dataclasses.is_dataclass(v):
            yield from _leaves(v, where)
        elif isinstance(v, dict) and v and all(dataclasses.is_dataclass(x) for x in v.values()):
            for k, x in v.items():
                yield from _leaves(x, where + (k,))
        else:
            yield where, v


def _comments_by_table(text: str) -> set[tuple[tuple[str, ...], str]]:
    """(the table's path, key) of each '# key = ...' comment line, the table and the key read by
    tomllib from the header line above it and from the comment's key."""
    out, table = set(), ()
    for line in text.split("\n"):          # not splitlines: "\x85" and "\u2028" are no line ends in TOML
        if line.startswith("["):
            node, table = tomllib.loads(line), ()
            while node:
                ((key, node),) = node.items()
                table += (key,)
        elif line.startswith("# ") and line != tomlio.HEADER:
            ((key, _),) = tomllib.loads(line[2:].split(" = ", 1)[0] + " = 0").items()
            out.add((table, key))
    return out


def _round_trip(cfg: C.Config, directory: Path, derived: dict | None = None) -> tuple[C.Config, str]:
    text = tomlio.dumps(cfg, derived)
    path = directory / "config.toml"
    path.write_text(text, encoding="utf-8")
    return C.load(path), text


def _check(cfg: C.Config, directory: Path, derived: dict | None = None) -> str:
    loaded, text = _round_trip(cfg, directory, derived)
    assert loaded == cfg
    assert repr(loaded) == repr(cfg)                   # also -0.0 against 0.0, and int against float
    assert tomllib.loads(text) == tomlio.to_toml_dict(cfg)
    unset = {(where[:-1], where[-1]) for where, v in _leaves(cfg) if v is None}
    assert _comments_by_table(text) == unset          # each unset key a comment under its own header
    return text


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(configs(), st.dictionaries(st.sampled_from(["solver.starts", "solver.intervals_stance",
                                                   "robot.torso.com", "constraints.max_torque_rate"]),
                                  st.one_of(TEXT, st.lists(TEXT, max_size=3), ANY_FLOAT, st.integers()),
                                  max_size=4))
def test_every_value_of_a_generated_config_round_trips(cfg, derived):
    with tempfile.TemporaryDirectory() as d:
        text = _check(cfg, Path(d), derived)
    suffix = "  (unset: derived from the other settings)"
    for key, value in derived.items():                 # a derived value is shown as a comment
        v = cfg
        for part in key.split("."):
            v = getattr(v, part)
        if v is None:                                  # ... that uncommented reads back as that value
            name = key.rsplit(".", 1)[1]
            shown = [tomllib.loads(line[2:].removesuffix(suffix))[name] for line in text.split("\n")
                     if line.startswith(f"# {name} = ") and line.endswith(suffix)]
            assert shown == [value]


@pytest.mark.parametrize("name", C.PRESETS)
def test_every_field_of_each_preset_round_trips(name, tmp_path):
    cfg = C.preset(name)
    loaded, text = _round_trip(cfg, tmp_path)
    leaves = list(_leaves(cfg))
    assert {w for w, _ in leaves} == {w for w, _ in _leaves(C.Config())}
    for (where, value), (where2, value2) in zip(leaves, _leaves(loaded), strict=True):
        assert where == where2 and type(value2) is type(value) and value2 == value, ".".join(where)
    _check(cfg, tmp_path)


def test_a_drive_table_merges_with_the_presets_entries(tmp_path):
    """What TOML cannot say loads back as the preset's.  The loader is right to merge: a user's
    [robot.drives.mine] adds a drive, and [robot.drives.knee] with one key changes that figure of
    the built-in drive, keeping its others; neither deletes the built-in drives.  So a Config
    built in Python whose robot.drives lacks "hip" and "knee" loads back with the preset's two
    in front, the rest the same, and no joint's drive changes (no actuator names the added
    entries); that Config then round-trips exactly."""
    mine = C.Drive(torque_constant=0.2, resistance=0.3, gear_ratio=80.0, voltage=48.0)
    default = C.Robot()
    robot = dataclasses.replace(default, hip=dataclasses.replace(default.hip, drive="mine"),
                                knee=dataclasses.replace(default.knee, drive="mine"), drives={"mine": mine})
    cfg = C.Config(robot=robot)
    loaded, text = _round_trip(cfg, tmp_path)
    assert "[robot.drives.mine]" in text and "[robot.drives.hip]" not in text
    assert loaded != cfg
    assert list(loaded.robot.drives) == ["hip", "knee", "mine"]
    assert loaded == dataclasses.replace(cfg, robot=dataclasses.replace(
        robot, drives={"hip": C.BUILTIN_DRIVE, "knee": C.BUILTIN_DRIVE, "mine": mine}))
    for joint in ("hip", "knee"):
        assert C.effective_drive(loaded.robot, getattr(loaded.robot, joint)) == mine
    _check(loaded, tmp_path)

    # an empty table (the paper preset's ideal joints name no drive) keeps the preset's entries
    paper = C.preset("paper")
    cfg = dataclasses.replace(paper, robot=dataclasses.replace(paper.robot, drives={}))
    loaded, text = _round_trip(cfg, tmp_path)
    assert "\n[robot.drives]\n" in text and loaded == paper

    # one key of a built-in drive's table: that figure changes, the drive's others stay
    (tmp_path / "knee.toml").write_text("[robot.drives.knee]\ntorque_rate_limit = 5000.0\n", encoding="utf-8")
    drives = C.load(tmp_path / "knee.toml").robot.drives
    assert drives == {"hip": C.BUILTIN_DRIVE,
                      "knee": dataclasses.replace(C.BUILTIN_DRIVE, torque_rate_limit=5000.0)}


def test_the_strings_and_names_that_broke_the_hand_written_toml(tmp_path, capsys):
    act = C.Actuator(lower=-1.0, upper=1.0, torque_limit=10.0, speed_limit=5.0)
    # names with quotes, spaces or newlines are refused at input (test_hostile_names_are_refused_naming_the_field);
    # the names accepted still need quoting as TOML keys (dots, slashes), and strings such as the
    # URDF's path may hold anything
    cfg = C.Config(robot=C.Robot(urdf='two\nlines "quoted" \\ back\ttab é', feet=["left.foot", "right/foot"],
                                 lock={"ns/joint.a": 0.1}, joint_types={"left.hip": "hip.v2.1"},
                                 actuators={"hip.v2.1": act, "ns/hi": act, "-": act}))
    text = _check(cfg, tmp_path)
    assert '[robot.actuators."hip.v2.1"]' in text and '[robot.actuators."ns/hi"]' in text
    assert 'urdf = "two\\nlines \\"quoted\\" \\\\ back\ttab é"' in text
    # `gaitopt config` reads it back and describes the robot of its URDF, which names no file: one
    # line naming the file, the newline in its name escaped
    capsys.readouterr()
    assert main(["config", str(tmp_path / "config.toml")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "two\\nlines" in err and "not found" in err


def test_the_layout_a_user_reads():
    text = tomlio.dumps(C.Config(), {"solver.starts": ["guess", "torque-squared"]})
    lines = text.split("\n")
    assert lines[0] == tomlio.HEADER and lines[1] == 'preset = "default"'
    assert "\n[robot.torso]\nlength = 0.6\nmass = 20.0\n# com = (unset: derived default)\n" in text
    assert '# starts = ["guess", "torque-squared"]  (unset: derived from the other settings)' in lines
    assert "\n\n\n" not in text and text.endswith("\n") and not text.endswith("\n\n")


def test_a_phase_without_pivots_has_no_empty_pivot_table():
    cfg = C.load(Path("examples/kelly_walker_toe_off.toml"))
    text = tomlio.dumps(cfg)
    assert "[gait.phases.toe.pivot]" in text and "[gait.phases.flat.pivot]" not in text
    assert "[robot.lock]" in text                  # a top-level empty table still shows where it goes
    assert C.from_dict(tomllib.loads(text)) == cfg


HOSTILE_NAMES = st.text(st.one_of(st.sampled_from(TRICKY + ["<", ">", "&", " ", "/"]), st.characters(codec="utf-8")),
                        max_size=12).filter(lambda n: not C.NAME_PATTERN.fullmatch(n))
NAMED = {"robot.drives": lambda n: {"robot": {"drives": {n: {}}}},
         "robot.actuators": lambda n: {"robot": {"actuators": {n: {}}}},
         "robot.hip.drive": lambda n: {"robot": {"hip": {"drive": n}}},
         "robot.joint_types.knee": lambda n: {"robot": {"joint_types": {"knee": n}}},
         "robot.lock": lambda n: {"robot": {"lock": {n: 0.0}}},
         "robot.mirror.a": lambda n: {"robot": {"mirror": {"a": n}}},
         "robot.feet[1]": lambda n: {"robot": {"feet": ["left_foot", n]}},
         "design.spring_types[0]": lambda n: {"design": {"spring_types": [n]}}}


@settings(max_examples=80, deadline=None)
@given(name=st.one_of(HOSTILE_NAMES, st.just("n" * 101), st.just("a" * 100_000)), field=st.sampled_from(list(NAMED)))
def test_hostile_names_are_refused_naming_the_field(name, field):
    """A name with a control character, a newline, a quote, an angle bracket, a space or non-ASCII,
    or over 100 characters, is refused where the config is read, naming the field, in one short
    line: it never reaches the MJCF, the HTML, a CSV header or a TOML file."""
    from gaitopt.errors import one_line
    with pytest.raises(C.ConfigError) as info:
        C.validate(C.from_dict(NAMED[field](name)))
    assert info.value.field == field, info.value
    line = one_line(info.value)
    assert len(line) < 400 and "a name has" in line
