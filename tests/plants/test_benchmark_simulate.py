"""The simulate benchmark runs end to end and its stick-phase claims hold (no timing asserted)."""

from __future__ import annotations

import json

from frictionlab.benchmarks.simulate import main


def test_benchmark_json_and_stick_phase_creep(capsys, monkeypatch):
    monkeypatch.delenv("FRICTIONLAB_PIN_THREADS", raising=False)  # the library default
    argv = ["--t-final", "0.3", "--batch", "4", "--batch-t-final", "0.1", "--repeats", "1"]
    argv += ["--long-batch-t-final", "0.2"]
    assert main([*argv, "--peer-budget", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    methods = [r["method"] for r in result["rows"]]
    assert methods[0].startswith("plants.simulate") and methods[1].startswith("solve_ivp")
    assert all(r["realtime_factor"] > 0 for r in result["rows"])
    # The goals are stated with their verdicts, the thread count with the per-core cost.
    goals = result["goals"]
    assert isinstance(goals["single_met"], bool) and isinstance(goals["batch_met"], bool)
    assert goals["batch_ns_per_step_per_core_needed"] == 10.0 * (result["threads"] or 1)
    lanes = [r for r in result["rows"] if "vectorised lanes" in r["method"]]
    if result["jit"]["available"]:
        # The goal's pair (B x 1 s), the labelled set-up-amortising pair (10x longer), the
        # list path, and (where the library pinned the workers, its default) the goal batch
        # with the workers unpinned.
        pinned = result["pinned_cpus"] is not None
        assert len(lanes) == 5 + pinned and [r["threads"] for r in lanes[1:4:2]] == [1, 1]
        assert "extra row" in lanes[2]["method"] and "extra row" not in lanes[0]["method"]
        assert lanes[2]["sim_s"] == 2 * lanes[0]["sim_s"]
        # The goal row: the library's defaults (pinned where numba runs the workqueue layer
        # on 2+ threads and CPUs), a new params batch each repeat; the list path labelled.
        assert result["goal_params_path"] == "params batch" == lanes[0]["params_path"]
        assert lanes[0]["pinned"] is result["goal_pinned"] is pinned
        workers = "pinned" if pinned else "unpinned"
        assert f"goal row: a new params batch each repeat, workers {workers}" in lanes[0]["method"]
        assert lanes[4]["params_path"] == "list" and "list" in lanes[4]["method"]
        assert "extra row" in lanes[4]["method"] and lanes[4]["pinned"] is pinned
        assert result["batch_list_over_params_batch"] == lanes[4]["wall_s"] / lanes[0]["wall_s"]
        if pinned:
            assert lanes[5]["pinned"] is False and "unpinned" in lanes[5]["method"]
            assert "extra row" in lanes[5]["method"] and "PIN_THREADS=0" in lanes[5]["method"]
            assert result["batch_unpinned"]["wall_s"] == lanes[5]["wall_s"]
            assert result["batch_unpinned"]["over_default"] == (
                lanes[5]["wall_s"] / lanes[0]["wall_s"]
            )
            # The library's default is back after the extra row.
            from plants import _thread_pinning

            assert _thread_pinning.pinned_cpus() == result["pinned_cpus"]
        else:
            assert result["batch_unpinned"] is None
        for r in lanes:
            assert 0.0 < r["kernel_share"] <= 1.0
            assert r["cpu_ns_per_step_per_trajectory"] > 0.0
        assert lanes[0]["one_thread_over_threads"] == lanes[1]["wall_s"] / lanes[0]["wall_s"]
    for r in result["rows"]:
        assert r["ns_per_step_per_core"] == r["ns_per_step_per_trajectory"] * r["threads"]
    # The compiled closed loop, the Python-stepped controller and the reference agree.
    assert result["batch_max_state_difference"] < 1e-9
    creep = result["creep"]
    # Ours: exactly at rest through the stick phase.
    assert creep["ours"]["drift_m"] == 0.0 and creep["ours"]["max_speed_m_s"] == 0.0
    # The regularised peer creeps (tanh friction cannot hold a body still under 2 N) ...
    assert creep["solve_ivp_tanh_1e-4"]["drift_m"] > 1e-6
    # ... and sign() friction either stalls at the stop or creeps as well.
    sign = creep["solve_ivp_sign"]
    assert sign["stalled"] or sign["drift_m"] > 0.0
    # The stop time agrees with the block-on-a-rough-rail estimate M v0 / (F_c - F) ~ 0.78 s.
    assert 0.6 < creep["t_stop_s"] < 0.9
