"""The gait library records every config value that shaped it, and
`hexapod-controller --gait-library FILE` refuses one trained for another config
with exit code 2 and a message naming the field by its config path (issue 14,
item 2; docs/motion.md "Gait library file").

Runs the built hexapod-train and hexapod-controller (HEXAPOD_BUILD_DIR, as
`tools/hexapod test` sets it); skipped where they are not built.
"""
import re
import subprocess

import pytest
import yaml

from hexapod_tools import paths

SHIPPED = paths.default_config().read_text()


def executable(name):
    path = paths.bin_dir() / name
    if not path.exists():
        pytest.skip(f"{name} is not built ({path})")
    return path


def edited(pattern, replacement, text=SHIPPED):
    out, n = re.subn(pattern, replacement, text, count=1, flags=re.M)
    assert n == 1, pattern
    return out


def train(directory, config_text, name):
    """Trains a library from `config_text`; returns (config path, library path)."""
    config = directory / f"{name}.yaml"
    config.write_text(config_text)
    library = directory / f"{name}.txt"
    result = subprocess.run([executable("hexapod-train"), "--config", config, "--out", library],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return config, library


def controller(config, library, *extra):
    # memq:// keeps it off the network. A library that loads goes on to the
    # loop, so a refusal that did not happen shows as a timeout or exit 0.
    return subprocess.run([executable("hexapod-controller"), "--config", config, "--gait-library", library,
                           "--lcm-url", "memq://", *extra], capture_output=True, text=True, timeout=60)


def recorded_inputs(library_text):
    """{config path: value} of the lines between the header and the first gait."""
    inputs = {}
    for line in library_text.splitlines()[1:]:
        if line.startswith("gait "):
            break
        if line and not line.startswith("#"):
            field, value = line.split(" ", 1)
            inputs[field] = value
    return inputs


def models(library_text):
    return library_text[library_text.index("\ngait tripod\n"):]


@pytest.mark.parametrize("field, pattern, replacement, expected", [
    ("ground.ky_n_per_m", r"^  ky_n_per_m: .*$", "  ky_n_per_m: 1955.0",
     "ground.ky_n_per_m: library 1955, config 3910"),
    ("robot.body.mass_kg", r"mass_kg: 2\.0\}", "mass_kg: 3.0}", "robot.body.mass_kg: library 3, config 2"),
])
def test_a_library_trained_with_another_ky_or_body_mass_is_refused_with_exit_2_naming_the_field(
        tmp_path, field, pattern, replacement, expected):
    _, library = train(tmp_path, edited(pattern, replacement), "other")
    shipped = tmp_path / "shipped.yaml"
    shipped.write_text(SHIPPED)
    result = controller(shipped, library, "--mode", "lockstep")
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"{library}: line " in result.stderr, result.stderr
    assert expected in result.stderr, result.stderr
    assert f"retrain with tools/hexapod train --config {shipped}" in result.stderr, result.stderr


def test_a_library_whose_recorded_inputs_all_match_loads_and_runs(tmp_path):
    config, library = train(tmp_path, SHIPPED, "shipped")
    result = controller(config, library, "--mode", "realtime", "--duration", "0.3")
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"library {library}" in result.stdout, result.stdout
    # A value training does not read (a PD gain) does not stop it loading.
    stiffer = tmp_path / "stiffer.yaml"
    stiffer.write_text(edited(r"^  hip_kp_n_m_per_rad: .*$", "  hip_kp_n_m_per_rad: 300.0"))
    result = controller(stiffer, library, "--mode", "realtime", "--duration", "0.3")
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_version_1_library_is_refused_saying_to_retrain(tmp_path):
    config, library = train(tmp_path, SHIPPED, "shipped")
    text = library.read_text()
    library.write_text(re.sub(r"^hexapod-gait-library \d+", "hexapod-gait-library 1", text, count=1))
    result = controller(config, library, "--mode", "lockstep")
    assert result.returncode == 2, result.stdout + result.stderr
    assert "format version 1 is not supported" in result.stderr, result.stderr
    assert "retrain with tools/hexapod train" in result.stderr, result.stderr


def leaves(node, prefix=""):
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from leaves(value, name + ".")
        else:
            yield name, value


OTHER_CHOICE = {"constant_speed": "ellipse", "von_mises": "bell", "cvode": "explicit", "hermite": "zero_velocity_cubic",
                "step": "quickstep", "tripod": "ripple", "open_loop": "tegotae", "flat": "slope",
                "blocks": "stairs", "trapezoidal": "explicit"}
# Fields valid only with another set with them: a slope's angles need kind slope.
COMPANIONS = {"terrain.slope_pitch_deg": {"terrain.kind": "slope"}, "terrain.slope_roll_deg": {"terrain.kind": "slope"}}


def changed(value):
    """Another valid value of the same kind: a number 10 % larger (0.01 if 0), a
    whole number plus one, the other boolean, another choice."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * 1.1 if value != 0 else 0.01
    if isinstance(value, list):
        return [changed(v) for v in value]
    return OTHER_CHOICE[value]


# Fields whose shipped value is the top of their range: changed downwards.
AT_THE_TOP = {"controller.feedback.surface_gain": 0.9}  # a fraction, shipped at 1


def set_field(config, field, value):
    node = config
    keys = field.split(".")
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] = value


def test_every_config_field_that_changes_the_trained_library_is_recorded_in_it(tmp_path):
    """Each field of the shipped config changed alone, the library retrained: if
    the models differ from the shipped ones, the field must be among the
    recorded inputs (so load() can refuse a library trained with another
    value). Fields whose change the trainer refuses are read by training too,
    and must be recorded as well."""
    shipped = yaml.safe_load(SHIPPED)
    _, library = train(tmp_path, SHIPPED, "shipped")
    base = library.read_text()
    recorded = set(recorded_inputs(base))

    def is_recorded(field):
        return field in recorded or any(r.startswith(field + "[") for r in recorded)

    unrecorded, changes_the_library = [], []
    for field, value in leaves(shipped):
        if field == "format_version":
            continue
        config = yaml.safe_load(SHIPPED)
        if field == "terrain.heightfield_file":  # another valid value is a grid file
            grid = tmp_path / "grid.txt"
            grid.write_text("0 0 0.1 2 2\n0 0.01\n0.01 0\n")
            new_value = str(grid)
        else:
            new_value = AT_THE_TOP[field] if field in AT_THE_TOP else changed(value)
        set_field(config, field, new_value)
        for companion, companion_value in COMPANIONS.get(field, {}).items():
            set_field(config, companion, companion_value)
        config_path = tmp_path / "changed.yaml"
        config_path.write_text(yaml.safe_dump(config, sort_keys=False))
        out = tmp_path / "changed.txt"
        result = subprocess.run([executable("hexapod-train"), "--config", config_path, "--out", out],
                                capture_output=True, text=True, timeout=120)
        assert "field '" not in result.stderr, f"{field} -> {new_value} is not a valid config: {result.stderr}"
        if result.returncode != 0 or models(out.read_text()) != models(base):
            changes_the_library.append(field)
            if not is_recorded(field):
                unrecorded.append(field)
    assert not unrecorded, f"fields that change the trained library but are not recorded in it: {unrecorded}"
    # The check can fail: the foot path's ground and mass terms do change it.
    for field in ("ground.ky_n_per_m", "robot.body.mass_kg", "simulator.gravity_m_per_s2",
                  "gait.foot_path.early_stance_dip_m.wave", "elanfis.seed",
                  "gait.foot_path.backward.stance_shift_m"):  # the backward DMPs' (docs/steering.md)
        assert field in changes_the_library, field


def test_every_recorded_input_names_a_field_of_the_config(tmp_path):
    _, library = train(tmp_path, SHIPPED, "shipped")
    fields = {field for field, _ in leaves(yaml.safe_load(SHIPPED))}
    for recorded in recorded_inputs(library.read_text()):
        assert re.sub(r"\[\d+\]$", "", recorded) in fields, recorded
