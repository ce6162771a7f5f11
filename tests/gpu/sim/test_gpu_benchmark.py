"""benchmarks/gpu.py end to end at tiny sizes on the simulator: it runs both problems on
CPU and device, finds them in agreement and writes its figures (timings are not checked)."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parents[3] / "benchmarks" / "gpu.py"


def test_benchmark_tiny(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_gpu", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "gpu.json"
    assert mod.main(["--tiny", "--json", str(out)]) == 0  # 0: every problem agreed
    res = json.loads(out.read_text())["results"]
    assert res and all(r["agree"] for r in res)
    assert res[0]["cells"] == 1000 and res[0]["bytes_per_step"] == 40 * 1000
    assert res[1]["problem"].startswith("bainite") and res[1]["bytes_per_step"] == 8 * 14 * 1000
    for r in res:
        assert r["gpu_rate"] > 0 and r["cpu_rate"] > 0
