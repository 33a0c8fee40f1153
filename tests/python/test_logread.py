"""The log reader: every channel decoded, truncated and corrupt logs kept up to the damage."""
import io
import struct

import lcm
import numpy as np
import pytest

import synthetic
from hexapod_tools import constants, logread
from hexapod_tools.cli import progress_bar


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


# ---------------------------------------------------------------- what is not a log

READERS = {
    "read_log": lambda path: logread.read_log(path, progress=False),
    "check": lambda path: logread.check(path),
    "iterate": lambda path: list(logread.EventReader(path)),
}


@pytest.mark.parametrize("reader", READERS)
@pytest.mark.parametrize("size", [1, 3, 5, 31, 1000, 3072, 65536])
def test_random_bytes_are_refused_as_holding_no_lcm_events(tmp_path, reader, size):
    junk = tmp_path / "random.lcmlog"
    junk.write_bytes(np.random.default_rng(1300 + size).bytes(size))
    with pytest.raises(logread.NotALogError, match="holds no LCM events") as err:
        READERS[reader](junk)
    assert str(junk) in str(err.value)


@pytest.mark.parametrize("reader", READERS)
def test_random_bytes_behind_a_sync_word_are_refused_with_the_byte_where_framing_breaks(tmp_path, reader):
    junk = tmp_path / "sync-then-random.lcmlog"
    junk.write_bytes(logread._SYNC_BYTES + np.random.default_rng(13).bytes(3072))
    with pytest.raises(logread.NotALogError, match="holds no LCM events") as err:
        READERS[reader](junk)
    assert f"framing breaks at byte 0 of {3072 + 4}" in str(err.value)


@pytest.mark.parametrize("reader", READERS)
def test_an_empty_file_is_refused(tmp_path, reader):
    empty = tmp_path / "empty.lcmlog"
    empty.write_bytes(b"")
    with pytest.raises(logread.NotALogError, match="empty.*holds no LCM events"):
        READERS[reader](empty)


@pytest.mark.parametrize("reader", READERS)
def test_a_text_file_is_refused_naming_its_first_bytes(tmp_path, reader):
    text = tmp_path / "notes.txt"
    text.write_text("run 12: tripod, 10 s, walked 1.2 m\n" * 50)
    with pytest.raises(logread.NotALogError, match="holds no LCM events") as err:
        READERS[reader](text)
    assert b"run ".hex(" ") in str(err.value)


@pytest.mark.parametrize("reader", READERS)
@pytest.mark.parametrize("tail", ["random", "text", "sync word, then junk"])
def test_a_log_that_turns_to_garbage_is_refused_at_the_byte_where_its_framing_breaks(log, tmp_path, reader, tail):
    path, _ = log
    valid = path.read_bytes()
    junk = {"random": np.random.default_rng(7).bytes(3072),
            "text": b"this is not an event\n" * 100,
            # A sync word with a channel length of 0 announces no event: junk, not a cut.
            "sync word, then junk": logread._SYNC_BYTES + bytes(40) + b"junk" * 50}[tail]
    bad = tmp_path / "garbage-tail.lcmlog"
    bad.write_bytes(valid + junk)
    with pytest.raises(logread.NotALogError) as err:
        READERS[reader](bad)
    message = str(err.value)
    assert f"byte {len(valid)} of {len(valid) + len(junk)}" in message
    assert f"after event {len(event_offsets(path))}" in message


@pytest.mark.parametrize("into", [2, 10, 37])      # inside the sync word, the header, the channel name
def test_a_log_cut_anywhere_inside_an_event_is_partial_not_refused(log, tmp_path, into):
    path, _ = log
    offsets = event_offsets(path)
    k = len(offsets) - 5
    short = synthetic.copy_truncated(path, tmp_path / "cut.lcmlog", offsets[k] + into)
    assert logread.check(short).events == k
    data = logread.read_log(short, progress=False)
    assert data.events == k and data.error == f"truncated after event {k} at byte {offsets[k]} of {offsets[k] + into}"


def test_a_log_cut_inside_its_first_event_is_refused(log, tmp_path):
    path, _ = log
    short = synthetic.copy_truncated(path, tmp_path / "cut.lcmlog", event_offsets(path)[1] - 3)
    with pytest.raises(logread.NotALogError, match="holds no LCM events.*inside its first event"):
        logread.read_log(short, progress=False)


def test_check_walks_the_same_events_as_the_reader(log, tmp_path):
    path, _ = log
    offsets = event_offsets(path)
    raw = bytearray(path.read_bytes())
    struct.pack_into(">I", raw, offsets[50] + 24, 0x7FFFFFF0)
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(bytes(raw))
    for p in (path, bad):
        scanned = logread.check(p)
        reader = logread.EventReader(p)
        assert scanned.events == len(list(reader)) == reader.events
        assert scanned.problems == reader.problems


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
    assert gaps[constants.STATE] == [(99, 102), (149, 151)]
    assert gaps[constants.JOINT_TARGETS] == [] and gaps[constants.CPG] == []
    counts = logread.channel_counts(data)
    assert counts[constants.STATE] == {"count": 198, "first": 0, "last": 200, "missing": 3,
                                       "gaps": [[99, 102], [149, 151]]}
    assert counts[constants.GAIT_COMMAND] == {"count": 1}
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
    bar = progress_bar(1000, "x", True, stream=stream)
    for i in range(1000):
        bar.update(1)
    bar.close()
    text = stream.getvalue()
    assert text.count("\r") <= 3                   # the first draw, maybe one more, and the final one
    last = text.split("\r")[-1]
    assert last.startswith("x: 100.0%|") and "0.98kB/0.98kB" in last and last.endswith("]\n"), text
