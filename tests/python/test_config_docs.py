"""The docs' config values and fit figures are those of the shipped config and the current code.

- docs/config.md lists every field of the shipped file with its unit and shipped value;
- docs/motion.md's "Configuration values" table gives each field's shipped value;
- docs/motion-benchmarks.md's fit table is what hexapod-train prints for the shipped config.
"""
import math
import re
import subprocess

import pytest
import yaml

from hexapod_tools import paths


def leaf_fields(node, prefix=""):
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from leaf_fields(value, name + ".")
        else:
            yield name


def shipped_config():
    return yaml.safe_load(paths.default_config().read_text())


def config_value(config, field):
    value = config
    for key in field.split("."):
        value = value[key]
    return value


def table_rows(doc):
    """The cells of every markdown table row whose first cell starts with a backtick."""
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 2 and cells[0].startswith("`"):
            yield cells


def section(doc, heading):
    start = doc.index(heading)
    end = doc.find("\n## ", start + len(heading))
    return doc[start:end if end >= 0 else len(doc)]


def same_value(documented, shipped):
    """A documented value (text) against the file's (parsed); numbers compare as numbers, so the
    doc's 1e-9 is the file's 1.0e-9."""
    if isinstance(shipped, bool) or not isinstance(shipped, (int, float)):
        return yaml.safe_load(documented) == shipped
    try:
        return float(documented) == float(shipped)
    except ValueError:
        return False


def test_every_config_field_has_a_row_with_a_unit_and_the_shipped_default():
    config = shipped_config()
    doc = (paths.ROOT / "docs" / "config.md").read_text()
    rows = {cells[0].strip("`"): cells for cells in table_rows(doc) if len(cells) >= 4}
    missing = [f for f in leaf_fields(config) if f not in rows]
    assert not missing, f"fields not in docs/config.md: {missing}"
    for field in leaf_fields(config):
        name, unit, default = rows[field][:3]
        assert unit, f"{field} has no unit column (use 1 for a pure number)"
        value = config_value(config, field)
        documented = yaml.safe_load(default.strip("` "))
        assert documented == value, f"{field}: the doc says {default}, the file has {value}"


def motion_config_table():
    """(field, documented value) pairs of docs/motion.md's "Configuration values" table. A row may
    name several fields of one section (`gait.stride_a_m`, `swing_height_b_m`; `elanfis.width_min/max`)
    with as many comma-separated values; bold and a trailing "(was ...)" are decoration."""
    doc = section((paths.ROOT / "docs" / "motion.md").read_text(), "## Configuration values")
    pairs = []
    for cells in table_rows(doc):
        names = [n.strip().strip("`") for n in cells[0].split(",")]
        prefix = names[0].rsplit(".", 1)[0] + "."
        fields = []
        for n in names:
            full = n if "." in n else prefix + n
            if "/" in full:                       # elanfis.width_min/max
                head, tail = full.rsplit("_", 1)
                fields += [f"{head}_{part}" for part in tail.split("/")]
            else:
                fields.append(full)
        text = re.sub(r"\(was [^)]*\)", "", cells[1]).replace("*", "")
        values = [v.strip() for v in text.split(",")]
        assert len(values) == len(fields), f"docs/motion.md row {cells[0]}: {len(fields)} fields, values {values}"
        pairs += list(zip(fields, values))
    return pairs


def test_the_motion_docs_config_table_gives_the_shipped_values():
    config = shipped_config()
    pairs = motion_config_table()
    assert len(pairs) >= 10, f"docs/motion.md's configuration table was not found or is nearly empty: {pairs}"
    for field, documented in pairs:
        shipped = config_value(config, field)
        assert same_value(documented, shipped), f"docs/motion.md says {field} is {documented}, the file has {shipped}"


def significant_digits(text):
    digits = text.lstrip("-").replace(".", "").lstrip("0")
    return max(len(digits), 1)


def rounded(value, digits):
    if value == 0:
        return 0.0
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))


def test_the_documented_fit_of_the_default_library_is_what_hexapod_train_prints(tmp_path):
    exe = paths.bin_dir() / "hexapod-train"
    if not exe.exists():
        pytest.skip(f"hexapod-train is not built ({exe})")
    out = subprocess.run([str(exe), "--config", str(paths.default_config()), "--out", str(tmp_path / "lib.txt")],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    printed = {}
    for line in out.splitlines():
        m = re.match(r"^(tripod|ripple|wave)\s+(hip|knee)\s+\S+\s+(\S+)\s+(\S+)$", line)
        if m:
            printed[(m[1], m[2])] = (float(m[3]), float(m[4]))
    assert len(printed) == 6, f"hexapod-train's fit table not found in:\n{out}"
    doc = section((paths.ROOT / "docs" / "motion-benchmarks.md").read_text(), "## Fit of the default library")
    documented = {}
    for line in doc.splitlines():
        m = re.match(r"^\|\s*(tripod|ripple|wave)\s*\|\s*(hip|knee)\s*\|\s*([-0-9.e]+)\s*\|\s*([-0-9.e]+)\s*\|$", line)
        if m:
            documented[(m[1], m[2])] = (m[3], m[4])
    assert set(documented) == set(printed), f"docs/motion-benchmarks.md's fit table has rows {sorted(documented)}"
    for key, (rms_text, max_text) in documented.items():
        for what, text, value in (("RMS", rms_text, printed[key][0]), ("max", max_text, printed[key][1])):
            assert rounded(value, significant_digits(text)) == float(text), \
                f"docs/motion-benchmarks.md: {' '.join(key)} {what} is {text} degree, hexapod-train prints {value}"
