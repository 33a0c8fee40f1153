"""The log reader: every channel decoded, truncated and corrupt logs kept up to the damage."""
import io
import struct

import lcm
import numpy as np
import pytest

import synthetic
from hexapod_tools import logread
from hexapod_tools.progress import Progress


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "hexapod.lcmlog"
    truth = synthetic.write_log(path, synthetic.Params(duration_s=3.0))
    return path, truth


def event_offsets(path):
    """Byte offsets of each event, from lcm.EventLog (the reference reader)."""
    ev = lcm.EventLog(str(path), "r")
    offsets = []
    while True:
        pos = ev.tell()
        if ev.read_next_event() is None:
            break
        offsets.append(pos)
    return offsets


def test_every_project_channel_is_decoded_and_unknown_ones_are_counted(log):
    path, truth = log
    data = logread.read_log(path, progress=False)
    assert not data.partial and data.error == ""
    assert len(data.state) == truth.n_states == 301
    assert len(data.targets) == len(data.cpg) == 301
    assert len(data.commands) == 1 and data.commands.gait[0] == "ripple"
    assert len(data.controller_stats) == len(data.sim_stats) == 3
    assert data.unknown_channels == {"SOMETHING_ELSE": 3}
    assert data.state.body_pos.shape == (301, 3)
    assert data.state.foot_pos.shape == (301, 6, 3)
    assert data.state.contact.dtype == bool and data.state.contact.shape == (301, 6)
    assert np.array_equal(data.state.seq, np.arange(301))
    assert data.state.t[-1] == pytest.approx(3.0)
    assert data.bytes_read == data.size


def test_bulk_decoding_matches_the_generated_types_message_by_message(log):
    path, _ = log
    bulk = logread.read_log(path, progress=False)
    each = logread.read_log(path, progress=False, bulk=False)
    for name, ch in bulk.channels.items():
        assert ch.field_names() == each.channels[name].field_names()
        for f in ch.fields:
            a, b = ch.fields[f], each.channels[name].fields[f]
            assert a.dtype == b.dtype and a.shape == b.shape, (name, f)
            assert np.array_equal(a, b), (name, f)


def test_event_framing_agrees_with_lcm_eventlog(log):
    path, _ = log
    ref = lcm.EventLog(str(path), "r")
    reader = logread.EventReader(path)
    for ev in reader:
        other = ref.read_next_event()
        assert (ev.eventnum, ev.timestamp, ev.channel, ev.data) == (
            other.eventnum, other.timestamp, other.channel, other.data)
    assert ref.read_next_event() is None
    assert not reader.partial


def test_a_log_truncated_mid_event_is_partial_and_keeps_everything_before_the_cut(log, tmp_path):
    path, _ = log
    offsets = event_offsets(path)
    k = len(offsets) // 2
    cut = offsets[k] + 37                    # inside event k
    short = synthetic.copy_truncated(path, tmp_path / "cut.lcmlog", cut)
    full = logread.read_log(path, progress=False)
    part = logread.read_log(short, progress=False)
    assert part.partial
    assert part.error == f"truncated after event {k} at byte {offsets[k]} of {cut}"
    assert part.events == k
    # Nothing lost before the cut: each channel is a prefix of the full read, of the right length.
    kept = {name: 0 for name in full.channels}
    for ev in list(logread.EventReader(path))[:k]:
        if ev.channel in kept:
            kept[ev.channel] += 1
    for name, ch in part.channels.items():
        assert len(ch) == kept[name], name
        for f in ch.fields:
            assert np.array_equal(ch.fields[f], full.channels[name].fields[f][:len(ch)]), (name, f)


def test_a_corrupt_length_is_skipped_to_the_next_event_and_reported(log, tmp_path):
    path, _ = log
    offsets = event_offsets(path)
    raw = bytearray(path.read_bytes())
    k = 200
    struct.pack_into(">I", raw, offsets[k] + 24, 0x7FFFFFF0)   # data length: far past the end
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(bytes(raw))
    data = logread.read_log(bad, progress=False)
    assert data.partial
    assert f"corrupt bytes {offsets[k]}..{offsets[k + 1]} skipped after event {k}" in data.error
    assert data.events == len(offsets) - 1          # only the damaged event is lost


def test_a_file_of_garbage_gives_a_message_not_an_exception(tmp_path):
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(bytes(range(256)) * 40)
    data = logread.read_log(junk, progress=False)
    assert data.partial and len(data.state) == 0
    assert data.error == f"corrupt or truncated after event 0 at byte 0 of {256 * 40}"


def test_a_missing_log_raises_log_error(tmp_path):
    with pytest.raises(logread.LogError, match="no such log"):
        logread.read_log(tmp_path / "nothing.lcmlog", progress=False)


def test_a_run_directory_reads_its_hexapod_lcmlog(log):
    path, truth = log
    assert len(logread.read_log(path.parent, progress=False).state) == truth.n_states


def test_seq_gaps_and_message_counts_name_the_missing_messages(tmp_path):
    path = tmp_path / "gaps.lcmlog"
    synthetic.write_log(path, synthetic.Params(duration_s=2.0, drop_state_seqs=(100, 101, 150)))
    data = logread.read_log(path, progress=False)
    gaps = logread.seq_gaps(data)
    assert gaps["HEXAPOD_STATE"] == [(99, 102), (149, 151)]
    assert gaps["HEXAPOD_JOINT_TARGETS"] == [] and gaps["HEXAPOD_CPG"] == []
    counts = logread.channel_counts(data)
    assert counts["HEXAPOD_STATE"] == {"count": 198, "first": 0, "last": 200, "missing": 3,
                                       "gaps": [[99, 102], [149, 151]]}
    assert counts["HEXAPOD_GAIT_COMMAND"] == {"count": 1}
    assert counts["SOMETHING_ELSE"] == {"count": 3, "unknown": True}


def test_progress_bar_draws_when_forced_and_stays_silent_off_a_terminal(log, capsys):
    path, _ = log
    logread.read_log(path, progress="always")
    err = capsys.readouterr().err
    assert "read hexapod.lcmlog" in err and "100.0%" in err
    logread.read_log(path, progress=True)          # auto: stderr is not a terminal under pytest
    assert capsys.readouterr().err == ""


def test_progress_redraws_are_throttled():
    stream = io.StringIO()
    bar = Progress(1000, "x", enabled=True, stream=stream)
    for i in range(1000):
        bar.update(i)
    bar.close()
    text = stream.getvalue()
    assert text.count("\r") <= 3                   # the first draw, maybe one more, and the final one
    assert text.endswith("99.9% [" + "#" * 30 + "] 999 B / 1000 B\n")
