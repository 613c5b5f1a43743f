"""What the operator view costs the control loop: HLC period jitter and step time, with and
without two connected pages.

Each repetition runs ``wmr-design deploy`` against the virtual robot for ``--seconds`` in
these conditions, in a rotating order:

- ``off``: no ``--view`` (the view process still records 2 annotated frames per second);
- ``view``: ``--view`` serving, no page connected;
- ``2 clients``: ``--view`` with two page-like HTTP clients in other processes (each reads
  /events at 20 Hz and fetches /frame.jpg for every new frame, as the page does, without
  rendering): what serving two pages costs deploy itself;
- ``2 clients nice``: the same two clients at niceness 19: what is left when they do not
  compete with the loop for the CPU (deploy's own cost: the frames handed to its view
  process, and that process);
- ``2 loads``: ``--view`` with no client, and two processes that only use the CPU the two
  clients use (6 % of a core each: busy 3 ms every 50 ms) and never touch the view: the
  control for ``2 clients``, what plain competition for the cores costs the loop;
- ``2 pages``: ``--view`` with two pages open in one headless Chromium on the same machine
  (two windows, each also decoding the frames and redrawing four uPlot charts);
- ``2 pages nice``: the same with every browser process held at niceness 19.  Chromium
  run as root raises its browser and GPU processes to niceness -8, above deploy's 0;
  this condition renices them all every 0.5 s (as running the browser as a normal
  user, or on another machine, would spare the loop).

From each run's ``summary.json``: the loop period (median, standard deviation = the HLC
period jitter, median absolute deviation = a robust spread, 99th percentile) and the HLC
step (median, 99th percentile); the CPU
time deploy's process used per second of run (user + system, from ``wait4``, less its
view process's), which counts what the view costs deploy itself whatever else loads the
machine; and the CPU time of deploy's view process (:mod:`wmr_design.view.process`, where
the overlays, JPEG encoding and HTTP run) per second of run.  The target (issue 16) is
that two connected pages change these by at most 5 % against ``view``.
Chromium shares the 2 cores with deploy and the virtual robot, as on a robot PC used as
the operator's screen, so ``2 pages`` adds the browser's own CPU to the view's;
``2 clients`` isolates the view's.  The machine is shared: each figure is the median over
the repetitions with its spread (min - max), and each condition is also compared with the
``view`` run of the same repetition (the median of those ratios, "paired").

The standard deviation of a 1 ms period is made by its few late samples (a few dozen to a
few hundred of 15000 carry most of it), so it moves by tens of percent between two runs of the same
condition; the median absolute deviation shows the spread of the other samples.  Judge
a condition by its paired figure over several repetitions.

Deploy runs with ``hardware/robot.toml``'s ``[deploy] realtime_priority``
(:mod:`wmr_design.deploy.realtime`: the loop's thread under ``SCHED_FIFO``, deploy's
other Python threads one priority below, a short interpreter switch interval);
``--realtime P`` sets another priority for every condition, ``--realtime 0`` the normal
scheduler.

Run: ``python3 benchmarks/view_overhead.py [--repeats 5] [--seconds 15] [--realtime 0]``
(needs chromium, chromium-driver and selenium, as the browser tests do).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from browser_support import chromium, quit_browser  # noqa: E402
from view_support import tolerant_robot_toml  # noqa: E402
from virtual_support import read_line, start_virtual_robot, stop  # noqa: E402

CONDITIONS = ("off", "view", "2 clients", "2 clients nice", "2 loads", "2 pages",
              "2 pages nice")
METRICS = (("loop_period_median", "period median", 1e3), ("loop_period_std", "jitter (std)", 1e3),
           ("loop_period_mad", "jitter (MAD)", 1e3), ("loop_period_p99", "period p99", 1e3),
           ("hlc_step_median", "step median", 1e6),
           ("hlc_step_p99", "step p99", 1e6), ("cpu_share", "deploy CPU %", 100.0),
           ("view_cpu_share", "view proc CPU %", 100.0))


def emulate_page(url: str, niceness: int = 0) -> None:
    """What the page asks of the server, until the server goes: /events, and each new frame
    (at ``niceness`` once the stream is open: a niced start could miss a short run)."""
    import http.client
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    events = http.client.HTTPConnection(parts.hostname, parts.port, timeout=10)
    events.request("GET", "/events")
    stream = events.getresponse()
    os.nice(niceness)
    shown = -1
    try:
        while True:
            line = stream.readline()
            if not line:
                return
            if not line.startswith(b"data: "):
                continue
            frame = json.loads(line[6:])["frame"]
            if frame != shown:
                shown = frame
                conn = http.client.HTTPConnection(parts.hostname, parts.port, timeout=10)
                conn.request("GET", f"/frame.jpg?n={frame}")
                conn.getresponse().read()
                conn.close()
    except OSError:
        return


def burn(share: float = 0.06, every: float = 0.05) -> None:
    """Use ``share`` of a core, in bursts every ``every`` s, until killed."""
    while True:
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < share * every:
            pass
        time.sleep((1.0 - share) * every)


def renice(driver, deploy: subprocess.Popen) -> None:
    """Hold every process of the driver's browser at niceness 19 while deploy runs."""
    while deploy.poll() is None:
        found = subprocess.run(["pgrep", "-f", driver.wmr_profile], capture_output=True,
                               text=True).stdout.split()
        for pid in found:
            try:
                os.setpriority(os.PRIO_PROCESS, int(pid), 19)
            except OSError:
                pass  # gone already
        time.sleep(0.5)


def run(condition: str, seconds: float, runs: Path, config: Path) -> dict:
    """One deploy run in ``condition`` with robot file ``config``; its summary's timing."""
    driver = chromium() if condition.startswith("2 pages") else None  # ready before the run
    vr, port, camera = start_virtual_robot("--duration", str(seconds + 60))
    clients: list[subprocess.Popen] = []
    try:
        cmd = [sys.executable, "-m", "wmr_design.cli", "deploy", "--config", str(config),
               "--port", port, "--camera", camera, "--goal", "2.7,2.1", "--runs", str(runs),
               "--duration", str(seconds)]
        if condition != "off":
            cmd += ["--view", "0"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        run_dir = Path(read_line(proc, 60.0).split(": ", 1)[1])
        url = read_line(proc, 10.0).split(": ", 1)[1] if condition != "off" else ""
        niceness = "19" if condition.endswith("nice") else "0"
        clients += [subprocess.Popen([sys.executable, __file__, "--page", url, "--nice", niceness])
                    for _ in range(2 if condition.startswith("2 clients") else 0)]
        clients += [subprocess.Popen([sys.executable, __file__, "--burn"])
                    for _ in range(2 if condition == "2 loads" else 0)]
        if driver is not None:
            if condition.endswith("nice"):
                threading.Thread(target=renice, args=(driver, proc), daemon=True).start()
            driver.get(url)
            driver.switch_to.new_window("window")
            driver.get(url)
        _, status, usage = os.wait4(proc.pid, 0)  # as proc.wait(), with the CPU time
        proc.returncode = os.waitstatus_to_exitcode(status)
        client_cpu = 0.0
        for c in clients:
            if condition == "2 loads":
                c.kill()
            _, _, used = os.wait4(c.pid, 0)
            c.returncode = 0
            client_cpu += used.ru_utime + used.ru_stime
        summary = json.loads((run_dir / "summary.json").read_text())
        view_cpu = summary["view"].get("cpu_seconds", 0.0)  # deploy waited for it: in usage
        summary["timing"]["cpu_share"] = ((usage.ru_utime + usage.ru_stime - view_cpu)
                                          / summary["duration"])
        summary["timing"]["clients_cpu_share"] = client_cpu / summary["duration"]
        summary["timing"]["view_cpu_share"] = view_cpu / summary["duration"]
        if driver is not None:
            loaded = driver.execute_script("return window.wmrView.framesLoaded")
            summary["timing"]["page_frames"] = loaded
        return summary["timing"]
    finally:
        for c in clients:
            if c.returncode is None:  # the run failed: no load outlives it
                c.kill()
                c.wait()
        if driver is not None:
            quit_browser(driver)
        stop(vr)


def main() -> None:
    """Run the conditions and print the table."""
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--conditions", default=",".join(CONDITIONS),
                    help="comma-separated subset of: " + ", ".join(CONDITIONS))
    ap.add_argument("--realtime", type=int, default=None, metavar="P",
                    help="[deploy] realtime_priority of every run (SCHED_FIFO for the loop; "
                         "0: the normal scheduler; default: robot.toml's)")
    ap.add_argument("--page", metavar="URL", help=argparse.SUPPRESS)  # one emulated page
    ap.add_argument("--nice", type=int, default=0, help=argparse.SUPPRESS)  # its niceness
    ap.add_argument("--burn", action="store_true", help=argparse.SUPPRESS)  # one CPU load
    args = ap.parse_args()
    if args.burn:
        burn()
    if args.page:
        emulate_page(args.page, args.nice)
        return
    conditions = tuple(c for c in CONDITIONS if c in args.conditions.split(","))
    results: dict[str, list[dict]] = {c: [] for c in conditions}
    with tempfile.TemporaryDirectory() as tmp:
        config = tolerant_robot_toml(Path(tmp))  # a camera stall on the loaded machine: go on
        if args.realtime is not None:
            text, n = re.subn(r"(?m)^realtime_priority = \d+",
                              f"realtime_priority = {args.realtime}", config.read_text())
            assert n == 1, "robot.toml has no [deploy] realtime_priority line"
            config.write_text(text)
        for r in range(args.repeats):
            k = r % len(conditions)
            order = conditions[k:] + conditions[:k]
            for c in order:
                t = run(c, args.seconds, Path(tmp) / "runs", config)
                results[c].append(t)
                print(f"repeat {r + 1} {c:8s} " + "  ".join(
                    f"{label} {t[key] * scale:.3f}" for key, label, scale in METRICS), flush=True)
            time.sleep(1.0)
    print(f"\n{args.repeats} repeats of {args.seconds:g} s each; median (min - max) over the "
          "repeats; periods in ms, steps in us, CPU in % of a core (deploy's process with its "
          "start-up, without its view process; the view process); 'vs view': of the medians; "
          "'paired': median over the repeats of the ratio to the same repeat's view run")
    others = [c for c in conditions if c not in ("off", "view")]
    print(f"{'':14s}" + "".join(f"{c:>26s}" for c in conditions)
          + "".join(f"{c + ' vs view':>20s}" for c in others)
          + "".join(f"{c + ' paired':>20s}" for c in others))
    for key, label, scale in METRICS:
        cells, med = [], {}
        for c in conditions:
            v = [t[key] * scale for t in results[c]]
            med[c] = statistics.median(v)
            cells.append(f"{med[c]:.3f} ({min(v):.3f}-{max(v):.3f})")
        diffs = [100.0 * (med[c] - med["view"]) / med["view"] for c in others]
        # the same repeat's runs are a minute apart: their ratio is less moved by the load
        paired = [100.0 * (statistics.median(a[key] / b[key] for a, b in
                                             zip(results[c], results["view"])) - 1.0)
                  for c in others]
        print(f"{label:14s}" + "".join(f"{x:>26s}" for x in cells)
              + "".join(f"{d:>+19.1f}%" for d in diffs)
              + "".join(f"{d:>+19.1f}%" for d in paired))
    for c in others:
        if c.startswith("2 clients") or c == "2 loads":
            cpu = [round(100 * t["clients_cpu_share"], 1) for t in results[c]]
            print(f"{c}: their own CPU per run, % of a core: {cpu}")
        else:
            frames = [t.get("page_frames", 0) for t in results[c]]
            print(f"{c}: frames the second page loaded per run of {args.seconds:g} s: {frames}")


if __name__ == "__main__":
    main()
