"""`tools/hexapod foxglove`: a live LCM session, or a log played back, served to Foxglove over the
Foxglove WebSocket protocol, through the Foxglove SDK's server (`foxglove.start_server`).

The channels, schemas and 3-D scene are those of `export --format mcap` (one `FoxgloveOutput`
makes both): every project LCM channel as JSON with its JSON Schema, /tf and /scene. Message
times are simulation time, and the server broadcasts the simulation time of each state
(Foxglove's "Time" capability), so the app's clock is the robot's.

Where the messages go, and where they may be dropped (never where the run could feel it):
1. LCM -> the bridge: the bridge is one more UDP multicast subscriber; nothing it does can
   block the simulator, the controller or the logger, which each have their own socket.
2. The bridge queue (`--queue`, messages): the LCM thread only puts each message on a bounded
   queue, and drops it (counted: `bridge_dropped`) if the queue is full; a second thread
   decodes, converts and hands messages to the server.
3. Each client's outbox: the SDK keeps a bounded queue per client (`--client-queue`,
   its message_backlog_size) and, when a client does not read, drops that client's oldest
   messages; other clients are not held up. The SDK does not report how many it dropped, so
   the bridge counts what it offered each client (`clients[id].offered`, by the client's
   subscriptions); a client can count its own gaps by the messages' `seq`.

It binds to 127.0.0.1 by default; any other address needs --allow-remote (whoever can reach
the port sees the robot's data, and the protocol has no authentication).
"""
import ipaddress
import json
import os
import queue
import signal
import sys
import threading
import time
from pathlib import Path

from . import logread, paths

describe = ("Serve a live LCM session, or a log played back, to Foxglove over WebSocket "
            "(the SDK's server; localhost only unless --allow-remote).")

DEFAULT_PORT = 8765
DEFAULT_CLIENT_QUEUE = 256
DEFAULT_QUEUE = 4096


def add_arguments(parser):
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--lcm-url", default=os.environ.get("LCM_DEFAULT_URL", ""),
                        help="serve the live LCM session on this URL (default: LCM's default, or $LCM_DEFAULT_URL)")
    source.add_argument("--log", help="play back this log (or run directory) instead of listening to LCM")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="--log: playback rate, 1 = as logged (default), 0 = as fast as possible")
    parser.add_argument("--loop", action="store_true", help="--log: start again at the end")
    parser.add_argument("--wait-for-client", action="store_true",
                        help="--log: start playing once the first client has subscribed to every topic, "
                             f"or has subscribed to no new one for {SUBSCRIPTIONS_SETTLE_S:g} s")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1, loopback only)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0 picks a free one)")
    parser.add_argument("--allow-remote", action="store_true",
                        help="allow a --host that is not a loopback address (anyone who reaches it sees the data)")
    parser.add_argument("--client-queue", type=int, default=DEFAULT_CLIENT_QUEUE,
                        help=f"messages buffered per client before its oldest are dropped (default {DEFAULT_CLIENT_QUEUE})")
    parser.add_argument("--queue", type=int, default=DEFAULT_QUEUE,
                        help=f"messages buffered between LCM and the server before new ones are dropped (default {DEFAULT_QUEUE})")
    parser.add_argument("--config", help="the robot's geometry for the scene (default: the log's config.yaml, "
                                         "else config/hexapod.yaml)")
    parser.add_argument("--channels", help="only LCM channels whose whole name matches this regex")
    parser.add_argument("--no-scene", action="store_true", help="leave out /tf and /scene")
    parser.add_argument("--duration", type=float, help="stop after this many seconds (default: Ctrl-C or SIGTERM; "
                                                        "with --log, its end)")
    parser.add_argument("--stats-file", help="write the bridge's counts here as JSON (every second, and at the end)")


def is_loopback(host: str) -> bool:
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


# --wait-for-client: how long without a new subscription counts as a client's full set.
SUBSCRIPTIONS_SETTLE_S = 1.0


class Clients:
    """The server listener: which client subscribes to which topic, and what the bridge offered
    each (callbacks come from the SDK's threads)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.topics = {}      # client id -> set of topics
        self.offered = {}     # client id -> messages handed to the SDK for it
        self.connected = {}   # client id -> first subscription time
        self.subscribed = threading.Event()
        self.last_subscription = 0.0  # time.monotonic() of the latest subscription

    def on_subscribe(self, client, channel):
        with self.lock:
            self.topics.setdefault(client.id, set()).add(channel.topic)
            self.offered.setdefault(client.id, 0)
            self.connected.setdefault(client.id, time.time())
            self.last_subscription = time.monotonic()
        self.subscribed.set()

    def on_unsubscribe(self, client, channel):
        with self.lock:
            self.topics.get(client.id, set()).discard(channel.topic)

    def offer(self, logged: dict):
        if not logged:
            return
        with self.lock:
            for cid, topics in self.topics.items():
                self.offered[cid] += sum(n for topic, n in logged.items() if topic in topics)

    def snapshot(self) -> dict:
        with self.lock:
            return {str(cid): {"topics": sorted(self.topics[cid]), "offered": self.offered.get(cid, 0)}
                    for cid in self.topics}


class Bridge:
    def __init__(self, output, server, clients, queue_size):
        self.output, self.server, self.clients = output, server, clients
        self.queue = queue.Queue(maxsize=queue_size)
        self.received, self.published = {}, {}
        self.bridge_dropped = 0
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.started = time.time()
        from .mcap_export import STATE_CHANNEL
        self._state_channel = STATE_CHANNEL

    # LCM's thread: never blocks.
    def on_lcm(self, channel, data):
        self.received[channel] = self.received.get(channel, 0) + 1
        try:
            self.queue.put_nowait((channel, data))
        except queue.Full:
            self.bridge_dropped += 1

    def publish(self, channel, data):
        with self.lock:
            logged = self.output.publish(channel, data)
            for topic, n in logged.items():
                self.published[topic] = self.published.get(topic, 0) + n
        if logged and channel == self._state_channel:
            self.server.broadcast_time(self.output.sim_ns)
        self.clients.offer(logged)

    def publisher_loop(self):
        while not (self.stop.is_set() and self.queue.empty()):
            try:
                channel, data = self.queue.get(timeout=0.1)
            except queue.Empty:
                continue
            self.publish(channel, data)

    def stats(self) -> dict:
        c = self.output.counts
        with self.lock:
            return {"seconds": round(time.time() - self.started, 3), "received": dict(self.received),
                    "published": dict(self.published), "bridge_dropped": self.bridge_dropped,
                    "queue": self.queue.maxsize, "decode_errors": dict(c.decode_errors),
                    "unknown_channels": dict(c.unknown_channels), "nonfinite": c.nonfinite,
                    "clients": self.clients.snapshot()}


def _wait_for_subscriptions(bridge, clients) -> bool:
    """Until every topic has a subscriber, or the subscriptions have settled; False on stop.

    The SDK registers a subscription before it calls on_subscribe, so has_sinks() is exact. A
    fixed wait after the first subscription is not: on a loaded machine a client's later
    subscriptions came more than 0.5 s after its first, and it missed the log's first messages."""
    while not bridge.stop.is_set() and not clients.subscribed.wait(0.1):
        pass
    while not bridge.stop.is_set():
        if all(ch.has_sinks() for ch in bridge.output.all_channels()):
            return True
        with clients.lock:
            quiet = time.monotonic() - clients.last_subscription
        if quiet >= SUBSCRIPTIONS_SETTLE_S:  # a client that wants only some topics
            return True
        bridge.stop.wait(0.02)
    return False


def _play_log(bridge, log, speed, loop, wait_for_client, clients):
    if wait_for_client and not _wait_for_subscriptions(bridge, clients):
        return
    while not bridge.stop.is_set():
        reader = logread.EventReader(log, progress=False)
        first, start = None, time.monotonic()
        for ev in reader:
            if bridge.stop.is_set():
                return
            if speed > 0:
                if first is None:
                    first = ev.timestamp
                due = start + (ev.timestamp - first) / 1e6 / speed
                delay = due - time.monotonic()
                if delay > 0 and bridge.stop.wait(delay):
                    return
            bridge.publish(ev.channel, ev.data)
        if reader.problems:
            print(f"foxglove: warning: the log is partial ({'; '.join(reader.problems)})", flush=True)
        if not loop:
            return


def run(args) -> int:
    if not is_loopback(args.host) and not args.allow_remote:
        print(f"foxglove: error: --host {args.host} is not a loopback address: anyone who can reach it would see "
              f"the robot's data (the protocol has no authentication); add --allow-remote to bind it anyway",
              file=sys.stderr)
        return 2
    if args.client_queue < 1 or args.queue < 1:
        print("foxglove: error: --client-queue and --queue must be at least 1", file=sys.stderr)
        return 2
    import foxglove
    from foxglove.websocket import Capability

    from .mcap_export import FoxgloveOutput

    log = logread.log_path(args.log) if args.log else None
    if log is not None:
        logread.check(log)  # refuses a file that is not a log (exit 2) before serving anything
    config = None
    if not args.no_scene:
        config = logread.load_config(log, args.config) if log else logread.load_config(
            None, args.config or paths.default_config())
    context = foxglove.Context()
    output = FoxgloveOutput(context, config, keep=logread.channel_filter(args.channels))
    clients = Clients()
    server = foxglove.start_server(name="hexapod", host=args.host, port=args.port, context=context,
                                   server_listener=clients, capabilities=[Capability.Time],
                                   message_backlog_size=args.client_queue)
    bridge = Bridge(output, server, clients, args.queue)
    host = f"[{args.host}]" if ":" in args.host else args.host
    url = f"ws://{host}:{server.port}"
    source = f"log {log} at {args.speed:g}x" if log else f"LCM {args.lcm_url or '(default URL)'}"
    print(f"foxglove: serving {source} on {url} (topics: {', '.join(output.topics())})", flush=True)
    print(f"foxglove: to watch it, open Foxglove and choose Open connection -> Foxglove WebSocket -> {url}"
          f" (or {server.app_url()})", flush=True)

    def stop(*_):
        bridge.stop.set()

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    deadline = time.monotonic() + args.duration if args.duration else None

    def write_stats():
        if args.stats_file:
            path = Path(args.stats_file)
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(json.dumps(bridge.stats(), indent=1))
            tmp.replace(path)

    threads = []
    lc = None
    if log is not None:
        threads.append(threading.Thread(target=_play_log, name="playback", daemon=True,
                                        args=(bridge, log, args.speed, args.loop, args.wait_for_client, clients)))
    else:
        import lcm
        lc = lcm.LCM(args.lcm_url) if args.lcm_url else lcm.LCM()
        lc.subscribe(".*", bridge.on_lcm)
        threads.append(threading.Thread(target=bridge.publisher_loop, name="publisher", daemon=True))
    for t in threads:
        t.start()
    next_stats = time.monotonic() + 1.0
    try:
        while not bridge.stop.is_set():
            if lc is not None:
                try:
                    lc.handle_timeout(50)
                except OSError:   # a signal (SIGINT, SIGTERM) interrupted the wait
                    if not bridge.stop.is_set():
                        raise
            else:
                if not threads[0].is_alive():
                    break
                bridge.stop.wait(0.05)
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                break
            if now >= next_stats:
                write_stats()
                next_stats = now + 1.0
    finally:
        bridge.stop.set()
        for t in threads:
            t.join(timeout=5)
        for s, handler in previous.items():
            signal.signal(s, handler)
        write_stats()
        server.stop()
    s = bridge.stats()
    print(f"foxglove: published {sum(s['published'].values())} messages "
          f"({', '.join(f'{k} {v}' for k, v in s['published'].items()) or 'none'}); "
          f"bridge queue dropped {s['bridge_dropped']}", flush=True)
    for cid, c in s["clients"].items():
        print(f"foxglove: client {cid}: offered {c['offered']} messages on {len(c['topics'])} topics "
              f"(past {args.client_queue} waiting, the SDK drops its oldest)", flush=True)
    return 0


main = logread.command_main("foxglove", run)
