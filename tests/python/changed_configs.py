"""The config changes the walking tests try beyond the shipped config, one value at a time
(points of issue 14's envelope), and a config file with one of them applied."""
import yaml

from hexapod_tools import paths

CHANGED = {
    "ground Ky x0.5": {"ground": {"ky_n_per_m": 1955.0}},
    "Coulomb mu 0.5": {"ground": {"mu": 0.5}},
    "body 3 kg": {"robot": {"body": {"mass_kg": 3.0}}},
    "PD kp 100": {"joint_control": {"hip_kp_n_m_per_rad": 100.0, "knee_kp_n_m_per_rad": 100.0}},
    "period 1.5 s": {"gait": {"period_s": 1.5}},
}


def merged(base, edits):
    """`base` with `edits` ({section: {field: value}}) written into it; a field the config
    does not have is an error (the processes would refuse it)."""
    for key, value in edits.items():
        if isinstance(value, dict):
            merged(base[key], value)
        else:
            assert key in base, key
            base[key] = value
    return base


def write_changed(tmp_path, edits):
    """The shipped config with `edits`, written to tmp_path / changed.yaml: its path."""
    config = merged(yaml.safe_load(paths.default_config().read_text()), edits)
    path = tmp_path / "changed.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path
