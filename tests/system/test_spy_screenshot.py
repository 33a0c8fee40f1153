"""lcm-spy seen working: `tools/hexapod spy` under Xvfb during a short real-time run (with one
gait command, so that every project channel is on the wire), a screenshot of its window taken
with ImageMagick's `import`, and a check that the window lists the project's channels with
their decoded type names.

How the check works, since no OCR is used:
1. A Java agent (SpyProbe, compiled here; loaded into the JVM that `tools/hexapod spy` starts,
   through JAVA_TOOL_OPTIONS) reads lcm-spy's channel table from inside the program every
   half second: each row's Channel and Type as the table holds them, where the table sits on
   the screen, and a rendering of the table made by Swing itself (JTable.paint into an image).
   Once, it widens the window to 1100 x 340 px (lcm-spy opens at 800 x 600, too narrow for
   HEXAPOD_CONTROLLER_STATS), as a user would drag it; it changes nothing else.
2. The test asserts that the rows are the six project channels, each with the type lcm-spy
   decoded it as (robot_state_t, ...: lcm-spy shows the class of the hexapod package by its simple
   name; a channel it cannot decode shows "?? " and the message's first bytes).
3. It then takes the screenshot of the X screen, crops the table's place, and compares the
   Channel and Type columns pixel for pixel with Swing's own rendering of those rows: they
   must agree (the other columns, counts and rates, change between the two moments and are
   left out). So the pixels on the screen are the text of the rows in step 2: the window
   shows those names, not merely holds them.
The screenshot (cropped to the window) is written to the test's output directory;
docs/figures/lcm-spy.png is one such screenshot.
"""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from system_support import OUT, ROOT, namespace_or_skip, run_command

from hexapod_tools import constants, netns, paths, schema

ENV = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
# lcm-spy shows the decoded class by its simple name (robot_state_t); one it cannot decode as "?? HEX".
EXPECTED = {name: type_name for name, (_, type_name) in schema.CHANNELS.items()}
COMPARED_COLUMNS = ("Channel", "Type")
MAX_DIFFERENT_PIXELS = 0.01   # of the compared cells' pixels

PROBE = r"""
import java.awt.*;
import java.awt.image.BufferedImage;
import java.io.*;
import java.lang.instrument.Instrumentation;
import java.nio.file.*;
import javax.imageio.ImageIO;
import javax.swing.*;

public class SpyProbe {
  public static void premain(String arg, Instrumentation inst) {
    final File dir = new File(arg);
    Thread t = new Thread(() -> {
      while (true) {
        try {
          Thread.sleep(500);
          SwingUtilities.invokeAndWait(() -> dump(dir));
        } catch (Throwable e) {
          // the window may not be there yet
        }
      }
    }, "spy-probe");
    t.setDaemon(true);
    t.start();
  }

  static JTable find(Container c) {
    for (Component child : c.getComponents()) {
      if (child instanceof JTable) return (JTable) child;
      if (child instanceof Container) {
        JTable t = find((Container) child);
        if (t != null) return t;
      }
    }
    return null;
  }

  static boolean resized = false;

  static void dump(File dir) {
    for (Window w : Window.getWindows()) {
      if (!(w instanceof JFrame) || !w.isShowing()) continue;
      JTable table = find(((JFrame) w).getContentPane());
      if (table == null || !table.isShowing()) continue;
      if (!resized) {   // wider, as a user would drag it, so that the channel names fit
        resized = true;
        w.setSize(1100, 340);
        w.validate();
        return;
      }
      StringBuilder sb = new StringBuilder();
      Point wp = w.getLocationOnScreen();
      Point tp = table.getLocationOnScreen();
      Rectangle vis = table.getVisibleRect();
      sb.append("title\t").append(((JFrame) w).getTitle()).append('\n');
      sb.append("window\t" + wp.x + "\t" + wp.y + "\t" + w.getWidth() + "\t" + w.getHeight() + "\n");
      sb.append("table\t" + tp.x + "\t" + tp.y + "\t" + table.getWidth() + "\t" + table.getHeight() + "\n");
      sb.append("visible\t" + vis.x + "\t" + vis.y + "\t" + vis.width + "\t" + vis.height + "\n");
      for (int c = 0; c < table.getColumnCount(); c++) {
        Rectangle r = table.getCellRect(0, c, true);
        sb.append("column\t" + c + "\t" + table.getColumnName(c) + "\t" + r.x + "\t" + r.width + "\n");
      }
      for (int r = 0; r < table.getRowCount(); r++) {
        Rectangle rr = table.getCellRect(r, 0, true);
        sb.append("row\t" + r + "\t" + rr.y + "\t" + rr.height);
        for (int c = 0; c < table.getColumnCount(); c++) {
          Object v = table.getValueAt(r, c);
          sb.append("\t").append(v == null ? "" : v.toString().replace('\t', ' ').replace('\n', ' '));
        }
        sb.append('\n');
      }
      try {
        BufferedImage img = new BufferedImage(Math.max(1, table.getWidth()), Math.max(1, table.getHeight()),
                                              BufferedImage.TYPE_INT_RGB);
        Graphics2D g = img.createGraphics();
        table.paint(g);
        g.dispose();
        File png = new File(dir, "table.tmp.png");
        ImageIO.write(img, "png", png);
        Files.move(png.toPath(), new File(dir, "table.png").toPath(), StandardCopyOption.REPLACE_EXISTING);
        File txt = new File(dir, "dump.tmp");
        Files.write(txt.toPath(), sb.toString().getBytes("UTF-8"));
        Files.move(txt.toPath(), new File(dir, "dump.txt").toPath(), StandardCopyOption.REPLACE_EXISTING);
      } catch (IOException e) {
        // next time
      }
      return;
    }
  }
}
"""

PUBLISH_COMMAND = """
import sys, time
sys.path.insert(0, sys.argv[1])
import lcm, hexapod
msg = hexapod.gait_command_t()
msg.utime = int(time.time() * 1e6)
msg.gait = "tripod"
msg.period = 0.0
msg.transition_s = 0.0
lc = lcm.LCM(sys.argv[2])
lc.publish(sys.argv[3], msg.encode())
time.sleep(0.3)  # past the controller's gait_command_min_interval_s
v2 = hexapod.gait_command_v2_t()  # its successor, on its own channel
v2.utime = msg.utime
v2.gait = hexapod.gait_command_v2_t.KEEP_GAIT
v2.stride_scale = 1.0
lc.publish(sys.argv[4], v2.encode())
leg = hexapod.leg_command_t()  # a restore of a working leg: on the channel, and changes nothing
leg.utime = msg.utime
leg.leg_index = 1
leg.action = hexapod.leg_command_t.ACTION_RESTORE
lc.publish(sys.argv[5], leg.encode())
terrain = hexapod.terrain_under_feet_t()  # the run is on flat ground, where the simulator sends none
terrain.utime = msg.utime
terrain.kind = hexapod.terrain_under_feet_t.KIND_STEPS
terrain.normal = [[0.0, 0.0, 1.0]] * 6
lc.publish(sys.argv[6], terrain.encode())
"""


def need(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (tools/hexapod setup installs them)")


def build_probe(directory: Path) -> Path:
    src = directory / "SpyProbe.java"
    src.write_text(PROBE)
    classes = directory / "classes"
    classes.mkdir()
    subprocess.run(["javac", "-nowarn", "-d", str(classes), str(src)], check=True, capture_output=True, text=True)
    manifest = directory / "manifest.txt"
    manifest.write_text("Premain-Class: SpyProbe\n")
    jar = directory / "spyprobe.jar"
    subprocess.run(["jar", "cfm", str(jar), str(manifest), "-C", str(classes), "."], check=True)
    return jar


def free_display() -> int:
    for n in range(91, 200):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            return n
    pytest.skip("no free X display number")


@pytest.fixture
def xvfb():
    need("Xvfb", "import")
    n = free_display()
    proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 10
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if time.time() > deadline or proc.poll() is not None:
            proc.kill()
            pytest.fail("Xvfb did not start")
        time.sleep(0.1)
    yield f":{n}"
    proc.terminate()
    proc.wait(timeout=10)


@pytest.fixture
def namespace():
    with namespace_or_skip("hexapod-spy") as ns:
        yield ns


def read_dump(path: Path) -> dict:
    out = {"columns": {}, "rows": []}
    for line in path.read_text().splitlines():
        kind, *fields = line.split("\t")
        if kind in ("window", "table", "visible"):
            out[kind] = tuple(int(v) for v in fields)
        elif kind == "title":
            out["title"] = fields[0] if fields else ""
        elif kind == "column":
            out["columns"][fields[1]] = (int(fields[0]), int(fields[2]), int(fields[3]))
        elif kind == "row":
            out["rows"].append({"y": int(fields[1]), "height": int(fields[2]), "values": fields[3:]})
    return out


def channel_types(dump) -> dict:
    ci, ti = dump["columns"]["Channel"][0], dump["columns"]["Type"][0]
    return {r["values"][ci]: r["values"][ti] for r in dump["rows"]}


def compare_cells(dump, screen, rendered):
    """(different pixels, compared pixels) of the Channel and Type cells: the screenshot's
    pixels at the table's place against Swing's rendering of the table."""
    import numpy as np
    tx, ty, _, _ = dump["table"]
    vx, vy, vw, vh = dump["visible"]
    shot = np.asarray(screen.convert("RGB"), dtype=np.int16)
    ref = np.asarray(rendered.convert("RGB"), dtype=np.int16)
    different = compared = 0
    for name in COMPARED_COLUMNS:
        _, x, w = dump["columns"][name]
        for row in dump["rows"]:
            y, h = row["y"], row["height"]
            if y < vy or y + h > vy + vh or x < vx or x + w > vx + vw:
                continue    # scrolled out of sight
            a = shot[ty + y:ty + y + h, tx + x:tx + x + w]
            b = ref[y:y + h, x:x + w]
            assert a.shape == b.shape, (a.shape, b.shape)
            different += int(np.count_nonzero(np.abs(a - b).max(axis=2) > 8))
            compared += a.shape[0] * a.shape[1]
    return different, compared


def test_lcm_spy_window_lists_every_project_channel_with_its_decoded_type(xvfb, namespace, tmp_path):
    need("java", "javac", "jar")
    from PIL import Image
    if not paths.types_jar().exists():
        pytest.skip(f"the types jar is not built ({paths.types_jar()})")
    probe_dir = tmp_path / "probe"
    probe_dir.mkdir()
    jar = build_probe(tmp_path)
    url = netns.PRIVATE_URL
    env = dict(ENV, DISPLAY=xvfb, JAVA_TOOL_OPTIONS=f"-javaagent:{jar}={probe_dir}")
    spy = subprocess.Popen(namespace.cmd(sys.executable, "-m", "hexapod_tools", "spy", "--lcm-url", url),
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    out_dir = OUT / "lcm_spy_screenshot"
    run_proc = None
    try:
        time.sleep(3.0)   # lcm-spy up before the run
        run_proc = subprocess.Popen(namespace.cmd(*run_command(out_dir, "--mode", "realtime", "--gait", "tripod",
                                                               "--duration", 12, "--lcm-url", url, "--quiet")),
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ENV)
        time.sleep(3.0)
        types = str(paths.build_dir() / "lcmtypes" / "python")
        subprocess.run(namespace.cmd(sys.executable, "-c", PUBLISH_COMMAND, types, url, constants.GAIT_COMMAND,
                                     constants.GAIT_COMMAND_V2, constants.LEG_COMMAND, constants.TERRAIN), check=True,
                       timeout=30,
                       env=ENV)
        # Until the table holds every project channel (stats arrive once a second).
        deadline, dump = time.time() + 30, None
        while time.time() < deadline:
            dump_file = probe_dir / "dump.txt"
            if dump_file.exists():
                dump = read_dump(dump_file)
                if set(EXPECTED) <= set(channel_types(dump)):
                    break
            time.sleep(0.5)
        assert dump is not None, "the probe never found lcm-spy's window: " + (spy.stdout.read() if spy.poll() else "")
        listed = channel_types(dump)
        assert {k: v for k, v in listed.items() if k in EXPECTED} == EXPECTED, listed
        # Anything else on the wire (the run's start/end marks, LCM's self test) is not the
        # project's and shows as undecodable ("?? " and its fingerprint's first bytes).
        assert all(v.startswith("??") for k, v in listed.items() if k not in EXPECTED), listed
        time.sleep(1.5)   # let the window repaint what the table holds
        screen_file = tmp_path / "screen.png"
        for attempt in range(5):
            before = read_dump(probe_dir / "dump.txt")
            subprocess.run(["import", "-display", xvfb, "-window", "root", str(screen_file)], check=True, timeout=60)
            time.sleep(0.7)   # the probe's next dump, made after the screenshot
            after = read_dump(probe_dir / "dump.txt")
            rendered = Image.open(probe_dir / "table.png")
            rendered.load()
            same = lambda d: ([r["values"][:2] for r in d["rows"]], d["table"], d["visible"], d["columns"])
            if same(before) == same(after):
                break
        else:
            pytest.fail("lcm-spy's table kept changing between screenshots")
        assert after["title"], "the window has a title"
        screen = Image.open(screen_file)
        different, compared = compare_cells(after, screen, rendered)
        print(f"lcm-spy rows: {channel_types(after)}; {compared} pixels compared in the Channel and Type "
              f"columns, {different} differ")
        assert compared > 0, "no row of the table is on screen"
        assert different <= MAX_DIFFERENT_PIXELS * compared, f"{different} of {compared} pixels differ"
        wx, wy, ww, wh = after["window"]
        out_dir.mkdir(parents=True, exist_ok=True)
        screen.crop((wx, wy, wx + ww, wy + wh)).save(out_dir / "lcm-spy.png")
        if os.environ.get("HEXAPOD_UPDATE_FIGURES"):
            screen.crop((wx, wy, wx + ww, wy + wh)).save(ROOT / "docs" / "figures" / "lcm-spy.png")
    finally:
        spy.terminate()
        try:
            spy.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            spy.kill()
        if run_proc is not None:
            output, _ = run_proc.communicate(timeout=120)
            assert run_proc.returncode == 0, output
