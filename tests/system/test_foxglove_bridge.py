"""`tools/hexapod foxglove`: the live bridge to Foxglove, through the Foxglove SDK's server.

The clients here speak the Foxglove WebSocket protocol (foxglove.websocket.v1) with the
`websockets` library: they read the server's advertisement (each channel with its schema),
subscribe to every channel and count what arrives. They run inside the run's network
namespace, where the bridge's 127.0.0.1 is (this file is also the client's script:
`python test_foxglove_bridge.py client URL OUT.json SECONDS [--never-read]`).

- During a real-time run at 100 Hz, a reading client gets every channel's schema (the build's
  JSON Schemas, and foxglove.FrameTransform / foxglove.SceneUpdate) and at least 90 % of the
  run's states; every message it gets validates against its channel's schema.
- A client that subscribes to everything and never reads (a 4 kB receive buffer, no recv
  call) changes neither the run's overruns nor its log's completeness, set against a run of
  the same length with no bridge; the bridge stays up and the reading client still gets its
  90 %.
- Binding to an address that is not loopback is refused (exit 2) without --allow-remote.
- A log played back through the bridge reaches a client whole: every message of the log on
  its channel, the scene with each state.
"""
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

# The SDK's server (0.30) speaks the protocol under the subprotocol name foxglove.sdk.v1 (and
# refuses a handshake that offers only foxglove.websocket.v1); the Foxglove app offers it.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


# ---- the client (runs as a script inside the namespace) ---------------------------------------

def client_main(url, out_path, seconds, never_read=False, in_batches=False):
    from websockets.sync.client import connect

    host, port = url.split("//", 1)[1].split(":")
    deadline = time.time() + 20
    while True:  # the bridge may still be starting
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if never_read:
            # A tiny receive window (set before connecting), so that the server's writes back up at once.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        try:
            sock.connect((host, int(port)))
            break
        except OSError:
            sock.close()
            if time.time() > deadline:
                raise
            time.sleep(0.1)
    with connect(url, sock=sock, subprotocols=SUBPROTOCOLS, max_size=None,
                 max_queue=1 if never_read else 4096, open_timeout=20) as ws:
        result = _session(ws, seconds, never_read, in_batches)
    Path(out_path).write_text(json.dumps(result))


def _session(ws, seconds, never_read, in_batches=False):
    import struct

    from websockets.exceptions import ConnectionClosed
    info = json.loads(ws.recv(timeout=20))
    channels = {}
    end_of_advertise = time.time() + 3
    while time.time() < end_of_advertise:
        try:
            msg = ws.recv(timeout=0.2)
        except TimeoutError:
            if channels:
                break
            continue
        if isinstance(msg, str):
            op = json.loads(msg)
            if op.get("op") == "advertise":
                for ch in op["channels"]:
                    channels[ch["id"]] = ch
    subscriptions = {i + 1: ch for i, ch in enumerate(channels.values())}
    requests = [{"id": sid, "channelId": ch["id"]} for sid, ch in subscriptions.items()]
    # in_batches: the way a user's panels subscribe, a few topics at a time, the last batch
    # 0.6 s after the first: a fixed wait of 0.5 s after the first subscription loses messages.
    batches = [requests[i::3] for i in range(3)] if in_batches else [requests]
    for n, batch in enumerate(batches):
        if n:
            time.sleep(0.3)
        ws.send(json.dumps({"op": "subscribe", "subscriptions": batch}))
    result = {"server_info": info, "channels": list(channels.values()), "counts": {}, "samples": {},
              "state_seq": [], "time_messages": 0, "subscribed_at": time.time()}
    stop = time.time() + seconds
    if never_read:
        while time.time() < stop:   # holds the connection open and reads nothing
            time.sleep(0.2)
        # Then what is still on its way: what the server's outbox and the sockets held.
        drained = 0
        while True:
            try:
                ws.recv(timeout=2.0)
            except (TimeoutError, ConnectionClosed):
                break
            drained += 1
        result["drained"] = drained
    else:
        samples_left = {}
        while time.time() < stop:
            try:
                msg = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except ConnectionClosed:   # the server stopped (a log's end)
                break
            if isinstance(msg, str):
                continue
            if msg[0] == 2:
                result["time_messages"] += 1
                continue
            if msg[0] != 1:
                continue
            sid, _ = struct.unpack_from("<IQ", msg, 1)
            topic = subscriptions[sid]["topic"]
            payload = msg[13:]
            result["counts"][topic] = result["counts"].get(topic, 0) + 1
            left = samples_left.setdefault(topic, 50)
            if left:
                result["samples"].setdefault(topic, []).append(payload.decode())
                samples_left[topic] = left - 1
            if topic == constants.STATE:
                result["state_seq"].append(json.loads(payload)["seq"])
    result["subprotocol"] = ws.subprotocol
    return result


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "client":
    # The client process imports only what it needs; the channel names' one home is light.
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
    from hexapod_tools import constants  # noqa: E402
    client_main(sys.argv[2], sys.argv[3], float(sys.argv[4]), "--never-read" in sys.argv, "--in-batches" in sys.argv)
    sys.exit(0)


# ---- the tests ---------------------------------------------------------------------------------

import jsonschema  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from system_support import OUT, ROOT, load_log, namespace_or_skip, run, run_command, run_summary  # noqa: E402

from hexapod_tools import constants, lcm_jsonschema, logread, netns  # noqa: E402

PORT = 8765
URL = f"ws://127.0.0.1:{PORT}"
ENV = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
PROJECT_TOPICS = set(constants.CHANNELS) | {"/tf", "/scene"}  # both command channels among them
RUN_S = 10


@pytest.fixture
def namespace():
    with namespace_or_skip("hexapod-fox") as ns:
        yield ns


def bridge(ns, *args):
    cmd = ns.cmd(sys.executable, "-m", "hexapod_tools", "foxglove", "--port", PORT, *args)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ENV)


def client(ns, out, seconds, *flags):
    cmd = ns.cmd(sys.executable, __file__, "client", URL, out, seconds, *flags)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ENV)


def wait_serving(proc, timeout=30):
    """The bridge's first line says where it serves."""
    deadline = time.time() + timeout
    lines = []
    while time.time() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if line.startswith("foxglove: serving"):
            return lines
    proc.kill()
    raise AssertionError("the bridge did not start:\n" + "".join(lines) + (proc.stdout.read() or ""))


def stop(proc, timeout=30):
    proc.send_signal(2)
    out, _ = proc.communicate(timeout=timeout)
    return out


def realtime_run_in(ns, out, seconds):
    cmd = ns.cmd(*run_command(out, "--mode", "realtime", "--gait", "tripod", "--duration", seconds,
                              "--lcm-url", netns.PRIVATE_URL, "--quiet"))
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ENV)


def run_figures(out):
    """(controller overruns, controller cycles, simulator missed, log complete?) of a run."""
    data = load_log(out)
    summary = run_summary(out)
    gaps = logread.seq_gaps(data)
    complete = (summary["losses"] == [] and not data.partial
                and all(gaps[c] == [] for c in (constants.STATE, constants.JOINT_TARGETS, constants.CPG))
                and all(data.channels[c].seq[0] == 0 for c in (constants.STATE, constants.JOINT_TARGETS)))
    ctl, sim = data.controller_stats, data.sim_stats
    return {"overruns": int(np.sum(ctl.overruns)), "cycles": int(np.sum(ctl.cycles)),
            "missed": int(np.sum(ctl.missed_cycles)) + int(np.sum(sim.missed_cycles)),
            "complete": complete, "states": len(data.state), "data": data}


def check_schemas(result):
    """Every channel advertised, each with the schema the build generated (or the scene's)."""
    advertised = {ch["topic"]: ch for ch in result["channels"]}
    assert set(advertised) == PROJECT_TOPICS, sorted(advertised)
    built = lcm_jsonschema.load()
    for topic, ch in advertised.items():
        assert ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema", ch
        schema = json.loads(ch["schema"])
        jsonschema.Draft202012Validator.check_schema(schema)
        if topic.startswith("HEXAPOD_"):
            assert ch["schema"] == built[ch["schemaName"]], topic
    assert advertised["/tf"]["schemaName"] == "foxglove.FrameTransform"
    assert advertised["/scene"]["schemaName"] == "foxglove.SceneUpdate"
    return advertised


def validate_samples(result, advertised):
    for topic, payloads in result["samples"].items():
        validator = jsonschema.Draft202012Validator(json.loads(advertised[topic]["schema"]))
        for p in payloads:
            validator.validate(json.loads(p))


def test_a_client_gets_every_schema_and_the_states_of_a_realtime_run_and_a_client_that_never_reads_changes_nothing(
        namespace, tmp_path):
    # The same run twice: alone, then with the bridge serving a reading and a never-reading client.
    base_out, bridged_out = OUT / "foxglove_baseline", OUT / "foxglove_bridged"
    base = realtime_run_in(namespace, base_out, RUN_S)
    output, _ = base.communicate(timeout=180)
    assert base.returncode == 0, output
    baseline = run_figures(base_out)

    stats = tmp_path / "bridge.json"
    proc = bridge(namespace, "--lcm-url", netns.PRIVATE_URL, "--stats-file", stats)
    try:
        wait_serving(proc)
        slow = client(namespace, tmp_path / "slow.json", RUN_S + 8, "--never-read")
        reader = client(namespace, tmp_path / "reader.json", RUN_S + 6)
        time.sleep(2.0)  # both subscribed before the run starts
        run_proc = realtime_run_in(namespace, bridged_out, RUN_S)
        output, _ = run_proc.communicate(timeout=180)
        assert run_proc.returncode == 0, output
        for c in (reader, slow):
            out, _ = c.communicate(timeout=60)
            assert c.returncode == 0, out
        assert proc.poll() is None, "the bridge is still serving"
    finally:
        bridge_out = stop(proc) if proc.poll() is None else proc.stdout.read()
    bridged = run_figures(bridged_out)
    result = json.loads((tmp_path / "reader.json").read_text())
    slow_result = json.loads((tmp_path / "slow.json").read_text())
    bridge_stats = json.loads(stats.read_text())
    print(f"baseline {({k: v for k, v in baseline.items() if k != 'data'})}; "
          f"bridged {({k: v for k, v in bridged.items() if k != 'data'})}")
    print(f"reader counts {result['counts']}; never-reading client drained {slow_result['drained']} at the end; "
          f"bridge {bridge_stats}")
    print(bridge_out)

    # The reading client: every schema, >= 90 % of the run's states, all valid.
    advertised = check_schemas(result)
    check_schemas(slow_result)
    validate_samples(result, advertised)
    states = bridged["states"]
    got = result["counts"].get(constants.STATE, 0)
    assert got >= 0.9 * states, f"the client got {got} of the run's {states} states"
    assert len(set(result["state_seq"])) == got, "no state twice"
    assert result["counts"].get("/scene", 0) >= 0.9 * states
    assert result["time_messages"] > 0, "the server broadcasts the simulation time"

    # The never-reading client was offered everything and held the bridge up nowhere.
    assert bridge_stats["bridge_dropped"] == 0, bridge_stats
    offered = sorted(c["offered"] for c in bridge_stats["clients"].values())
    assert len(offered) == 2 and offered[0] > 0, bridge_stats["clients"]
    # What reached it in the end is a fraction of what it was offered: its outbox dropped the
    # rest (bounded: the SDK's --client-queue, plus what the kernel's socket buffers hold).
    assert slow_result["drained"] < 0.5 * offered[0], (slow_result["drained"], offered)

    # ... and changed nothing in the run: a complete log, and overruns and missed cycles
    # within 1 % of the cycles of the run without a bridge (both under the real-time bound).
    assert baseline["complete"] and bridged["complete"], (baseline["complete"], bridged["complete"])
    cycles = bridged["cycles"]
    assert bridged["overruns"] <= baseline["overruns"] + 0.01 * cycles, (baseline["overruns"], bridged["overruns"])
    assert bridged["missed"] <= baseline["missed"] + 0.01 * cycles, (baseline["missed"], bridged["missed"])
    assert bridged["overruns"] < 0.01 * cycles


def test_binding_beyond_loopback_needs_allow_remote(namespace, tmp_path):
    refused = subprocess.run(namespace.cmd(sys.executable, "-m", "hexapod_tools", "foxglove", "--host", "0.0.0.0",
                                           "--lcm-url", netns.PRIVATE_URL, "--duration", 1),
                             capture_output=True, text=True, timeout=60, env=ENV)
    assert refused.returncode == 2, refused.stdout + refused.stderr
    assert "--allow-remote" in refused.stderr and "Traceback" not in refused.stderr
    # Inside the namespace, whose only interface is its loopback, the explicit flag binds 0.0.0.0.
    allowed = subprocess.run(namespace.cmd(sys.executable, "-m", "hexapod_tools", "foxglove", "--host", "0.0.0.0",
                                           "--allow-remote", "--port", 0, "--lcm-url", netns.PRIVATE_URL,
                                           "--duration", 1),
                             capture_output=True, text=True, timeout=60, env=ENV)
    assert allowed.returncode == 0, allowed.stdout + allowed.stderr
    assert "serving" in allowed.stdout and "ws://0.0.0.0:" in allowed.stdout
    # The default is loopback.
    default = subprocess.run(namespace.cmd(sys.executable, "-m", "hexapod_tools", "foxglove", "--port", 0,
                                           "--lcm-url", netns.PRIVATE_URL, "--duration", 1),
                             capture_output=True, text=True, timeout=60, env=ENV)
    assert default.returncode == 0 and "ws://127.0.0.1:" in default.stdout, default.stdout + default.stderr
    assert "Open connection" in default.stdout


def test_a_log_played_back_reaches_a_client_whole(namespace, tmp_path):
    out = OUT / "foxglove_playback"
    result = run(out, "--mode", "lockstep", "--gait", "tripod", "--duration", 3, "--quiet")
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_log(out)
    # An outbox that holds the whole log (3 s, about 8000 messages): this checks that playback
    # offers a client every message. A client that stalls for more than the default 256
    # messages' worth (0.1 s at 2700 messages/s; seen under CI load: 10 of 5738 /tf lost) is the
    # slow-client case, which the real-time test above checks.
    proc = bridge(namespace, "--log", out, "--speed", 1, "--wait-for-client", "--client-queue", 20000)
    try:
        wait_serving(proc)
        c = client(namespace, tmp_path / "c.json", 3 + 8, "--in-batches")
        output, _ = c.communicate(timeout=60)
        assert c.returncode == 0, output
        bridge_out, _ = proc.communicate(timeout=30)  # ends with the log
    finally:
        if proc.poll() is None:
            proc.kill()
    got = json.loads((tmp_path / "c.json").read_text())
    advertised = check_schemas(got)
    validate_samples(got, advertised)
    expected = {name: len(ch) for name, ch in data.channels.items() if len(ch)}
    assert {k: v for k, v in got["counts"].items() if k.startswith("HEXAPOD_")} == expected, bridge_out
    assert got["counts"]["/scene"] == expected[constants.STATE]
    assert got["counts"]["/tf"] == 19 * expected[constants.STATE]
