"""Every field of the shipped config is documented in docs/config.md, with its unit."""
import yaml

from hexapod_tools import paths


def leaf_fields(node, prefix=""):
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from leaf_fields(value, name + ".")
        else:
            yield name


def test_every_config_field_has_a_row_with_a_unit_and_the_shipped_default():
    config = yaml.safe_load(paths.default_config().read_text())
    doc = (paths.ROOT / "docs" / "config.md").read_text()
    rows = {}
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 4 and cells[0].startswith("`"):
            rows[cells[0].strip("`")] = cells
    missing = [f for f in leaf_fields(config) if f not in rows]
    assert not missing, f"fields not in docs/config.md: {missing}"
    for field in leaf_fields(config):
        name, unit, default = rows[field][:3]
        assert unit, f"{field} has no unit column (use 1 for a pure number)"
        value = config
        for key in field.split("."):
            value = value[key]
        documented = yaml.safe_load(default.strip("` "))
        assert documented == value, f"{field}: the doc says {default}, the file has {value}"
