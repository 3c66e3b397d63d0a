"""``cell bench tactile`` runs end to end in a short window and writes its JSON summary."""

import json

from controller.cli import main

SUMMARY_KEYS = {"latency_p50_ms", "latency_p99_ms", "dropped_frames", "corrupt_frames_detected",
                "cpu_percent_per_sensor"}


def test_bench_tactile_writes_the_summary(tmp_path, capsys):
    out = tmp_path / "tactile.json"
    rc = main(["bench", "tactile", "--seconds", "0.6", "--baseline-samples", "10", "--robotiq-polls", "20",
               "--corrupt-per-s", "5", "--baseline", "--json", str(out)])
    assert rc == 0
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    summary = result["summary"]
    assert set(summary) == SUMMARY_KEYS
    assert set(summary["cpu_percent_per_sensor"]) == {"xela", "contactile"}
    assert summary["latency_p50_ms"] is not None and summary["latency_p50_ms"] > 0
    for name in ("xela", "contactile"):
        d = result["details"][name]
        assert d["presses"] > 0 and d["contact_events"] > 0 and d["false_contact_frames"] == 0
        assert d["corrupt_injected"] == 0 or d["corrupt_detected"] >= 1  # exact counts: driver tests
    assert result["robotiq"]["pymodbus_status_poll"]["p50_ms"] > 0
    # the bare pyserial baseline ran beside the drivers, and the ratios compare the same statistic
    bare, every = result["baseline"], result["details"]["contactile"]["latency_every_frame"]
    assert bare["frames"] > 100 and bare["latency_write_to_read"]["p99_ms"] > 0 and bare["dropped"] >= 0
    assert every["frames"] > 100
    assert result["ratios"]["contactile_every_frame_p99"] == round(
        every["write_to_consumer"]["p99_ms"] / bare["latency_write_to_read"]["p99_ms"], 2)
    assert {"contactile_p99_within_3x_bare", "no_frames_dropped_any_sensor"} <= set(result["targets"])
    assert result["run"]["gc"]["frozen_at_start"] > 0  # controller.rt_setup.freeze_heap ran
