"""lcm-spy with the project's types jar on the classpath."""
import os
import shutil
import subprocess
from pathlib import Path

from . import paths

describe = "Start lcm-spy with the project's types jar, on the project's LCM URL."

LCM_JAR = Path("/usr/share/java/lcm.jar")
JCHART_JAR = Path("/usr/share/java/jchart2d.jar")


def add_arguments(parser):
    parser.add_argument("--lcm-url", default=os.environ.get("LCM_DEFAULT_URL", ""),
                        help="LCM URL to watch (default: LCM's default, or $LCM_DEFAULT_URL)")
    parser.add_argument("--print-classpath", action="store_true",
                        help="print the classpath lcm-spy would use and exit")


def classpath() -> str:
    jar = paths.types_jar()
    if not jar.exists():
        raise SystemExit(f"the types jar is missing ({jar}): run tools/hexapod build")
    return f"{jar}:{LCM_JAR}:{JCHART_JAR}"


def main(args) -> int:
    cp = classpath()
    if args.print_classpath:
        print(cp)
        return 0
    if shutil.which("java") is None:
        raise SystemExit("java is not installed: run tools/hexapod setup")
    cmd = ["java", "-server", "-Djava.net.preferIPv4Stack=true", "-Xmx128m", "-ea", "-cp", cp, "lcm.spy.Spy"]
    if args.lcm_url:
        cmd += ["--lcm-url", args.lcm_url]
    print("spy:", " ".join(cmd))
    return subprocess.call(cmd)
