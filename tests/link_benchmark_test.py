"""Speed of the wire protocol: frame encode + decode (target >= 100 000 frames/s).

Run with ``python3 -m pytest -m benchmark --benchmark-enable tests/link_benchmark_test.py``.
The machine is shared, so the numbers are noisy; the assertion uses the median.
"""

from __future__ import annotations

import pytest

from wmr_design.link import protocol as P

N = 2000


def _encode_decode(msgs):
    wire = b"".join([P.encode(m, i & 0xFF) for i, m in enumerate(msgs)])
    return P.Decoder().feed(wire)


@pytest.mark.benchmark
@pytest.mark.parametrize("kind", ["drive", "telemetry"])
def test_encode_decode_rate(benchmark, kind):
    if kind == "drive":
        msgs = [P.Drive(v=0.12 + 1e-4 * (i % 50), omega=-0.5) for i in range(N)]
    else:
        msgs = [P.Telemetry(mcu_time=1000 * i, n_l=3.7, n_r=-3.6, pwm_l=120, pwm_r=-118,
                            count_l=10 * i, count_r=-10 * i, status=0x11, last_seq=i & 0xFF)
                for i in range(N)]
    out = benchmark(_encode_decode, msgs)
    assert len(out) == N
    rate = N / benchmark.stats.stats.median
    benchmark.extra_info["frames_per_second"] = rate
    assert rate >= 100_000, f"{rate:.0f} frames/s < 100 000"
