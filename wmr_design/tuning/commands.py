"""``wmr-design zn``: Ziegler-Nichols PI gains of a wheel motor or of PI_offset beside the
paper's Table 5."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``zn`` sub-command."""
    p = subparsers.add_parser(
        "zn", help="Ziegler-Nichols PI gains of a wheel speed loop (PWM counts per rad/s) "
                   "or of PI_offset",
        description="Ziegler-Nichols tuning of one wheel's PI speed controller on the "
                    "linearised motor model discretised at the LLC sample time, or of "
                    "PI_offset around both closed wheel loops (--motor offset), printed beside "
                    "the paper's Table 5.")
    p.add_argument("--motor", choices=("left", "right", "offset"), default="left",
                   help="the loop to tune: a wheel's, or PI_offset's with both wheel PIs "
                        "(config gains) closed")
    p.add_argument("--offset-output", choices=("error", "pwm"), default=None,
                   help="--motor offset: where PI_offset's output enters (default: the "
                        "config's llc.offset_output)")
    p.add_argument("--method", choices=("ultimate", "reaction"), default="ultimate")
    p.add_argument("--wheel-speed", type=float, default=1.8, metavar="RAD_S",
                   help="operating point of the linearisation (default 1.8 rad/s, Table 6)")
    p.add_argument("--measurement", choices=("window", "exact"), default="window",
                   help="speed the loop closes on: the MCU's moving-window encoder estimate "
                        "(default, as the real PI sees it) or the exact sampled wheel speed")
    p.add_argument("--delay", type=int, default=0, metavar="N",
                   help="extra pure delay in the loop, in samples (default 0)")
    p.add_argument("--config", metavar="FILE", help="configuration TOML (default: built-in)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_zn_command)


def loop_description(config: Any, measurement: str = "window", delay: int = 0,
                     offset_output: str | None = None) -> dict[str, Any]:
    """Which loop :func:`.ziegler_nichols.motor_loop` builds, as a dict (also used by the report).

    Keys: ``measurement``, ``window_samples`` (W of the encoder estimate, None for
    the exact measurement), ``speed_window`` [s] (None likewise),
    ``delay_samples`` and a one-line ``description``; with ``offset_output``
    ("error" or "pwm") the PI_offset loop of :func:`.ziegler_nichols.offset_loop`
    is described and the key ``offset_output`` added.
    """
    from ..sim.sensors import WheelEncoders

    ts = config.llc.sample_time
    if measurement == "window":
        w = WheelEncoders(config.encoder, ts).window
        what = (f"PWM -> MCU encoder speed estimate (moving window of {w} samples = "
                f"{w * ts * 1e3:g} ms)")
        window: dict[str, Any] = {"window_samples": w, "speed_window": config.encoder.speed_window}
    else:
        what = "PWM -> wheel speed sampled exactly (no encoder window)"
        window = {"window_samples": None, "speed_window": None}
    what += f", extra delay {delay} sample{'s' * (delay != 1)}" if delay else ", no extra delay"
    out = {"measurement": measurement, **window, "delay_samples": delay}
    if offset_output is not None:
        where = "wheel-speed errors (eq 26)" if offset_output == "error" else "PWM outputs"
        what = (f"PI_offset: Delta (added to the {where}) -> N_r - N_l, both wheel PIs closed "
                f"on {what}")
        out["offset_output"] = offset_output
    return {**out, "description": what}


def zn_result(config: Any, motor: str, method: str, wheel_speed: float = 1.8,
              measurement: str = "window", delay: int = 0,
              offset_output: str | None = None) -> dict[str, Any]:
    """The ``zn`` command's result as a dict (also used by the report).

    ``measurement`` and ``delay`` choose the loop as in
    :func:`.ziegler_nichols.motor_loop`; the key ``loop`` says which it was
    (:func:`loop_description`).  ``motor="offset"`` tunes PI_offset on
    :func:`.ziegler_nichols.offset_loop` (``offset_output`` default the config's);
    its Table 5 values are ``config.llc.pi_offset``.  The key
    ``pi_closed_loop`` gives the largest closed-loop pole modulus of the linear
    loop with the PI and whether it is below 1 (stable).
    """
    from .ziegler_nichols import (closed_loop_pole_radius, motor_loop, offset_loop,
                                  reaction_curve, ultimate_gain)

    if motor == "offset":
        offset_output = offset_output or config.llc.offset_output
        plant = offset_loop(config, offset_output, wheel_speed=wheel_speed,
                            measurement=measurement, delay=delay)
        paper = config.llc.pi_offset
    else:
        offset_output = None
        plant = motor_loop(config, motor, wheel_speed=wheel_speed, measurement=measurement,
                           delay=delay)
        paper = config.llc.pi_left if motor == "left" else config.llc.pi_right
    result = ultimate_gain(plant) if method == "ultimate" else reaction_curve(plant)
    radius = closed_loop_pole_radius(plant, result.gains["PI"])
    out = {"motor": motor, "wheel_speed": wheel_speed, "sample_time": config.llc.sample_time,
           "loop": loop_description(config, measurement, delay, offset_output),
           **result.to_dict(),
           "pi": result.gains["PI"].to_dict(),
           "paper_table5": {"kp": paper.kp, "ki": paper.ki},
           "pi_closed_loop": {"max_pole_radius": radius, "stable": radius < 1.0}}
    out["pi"].pop("kd")
    return out


def _zn_command(args: argparse.Namespace) -> int:
    from ..config import Config, load_config

    cfg = load_config(args.config) if args.config else Config()
    res = zn_result(cfg, args.motor, args.method, args.wheel_speed, args.measurement, args.delay,
                    args.offset_output)
    if args.json:
        json.dump(res, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    if args.motor == "offset":
        out_unit = "(rad/s)" if res["loop"]["offset_output"] == "error" else "counts"
        what, gain_unit = (f"PI_offset, Delta in {out_unit.strip('()')} -> N_r - N_l rad/s",
                           f"{out_unit}/(rad/s)")
    else:
        what, gain_unit = f"{args.motor} motor, PWM counts -> wheel speed rad/s", "counts/(rad/s)"
    print(f"Ziegler-Nichols, {args.method} method, {what} "
          f"(linearised at {args.wheel_speed} rad/s, T_s = {cfg.llc.sample_time * 1e3:g} ms)")
    print(f"  loop: {res['loop']['description']}")
    if args.method == "ultimate":
        print(f"  K_u = {res['ku']:.6g} {gain_unit}   T_u = {res['tu'] * 1e3:.6g} ms   "
              f"(simulated at K_u: period {res['check']['period'] * 1e3:.6g} ms, "
              f"amplitude ratio {res['check']['amplitude_ratio']:.4f})")
    else:
        print(f"  K = {res['K']:.6g} per {gain_unit}   L = {res['L'] * 1e3:.6g} ms   "
              f"T = {res['T'] * 1e3:.6g} ms")
    cl = res["pi_closed_loop"]
    print(f"  linear loop with the ZN PI: largest pole modulus {cl['max_pole_radius']:.6f} "
          f"({'stable' if cl['stable'] else 'UNSTABLE'})")
    print(f"  {'':10} {'ours':>12} {'Table 5':>12}")
    print(f"  {'k_p':10} {res['pi']['kp']:12.5g} {res['paper_table5']['kp']:12.5g}")
    print(f"  {'k_i [1/s]':10} {res['pi']['ki']:12.5g} {res['paper_table5']['ki']:12.5g}")
    return 0
