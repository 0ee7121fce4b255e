"""docs/results.md: each command rewrites its own section and leaves the others alone."""
from lgrhp_offline import results


def test_sections_are_replaced_in_place_and_kept_in_page_order(tmp_path):
    page = tmp_path / "results.md"
    results.update_section("closed-loop", "# Totals\n\n| a |\n| --- |\n| 1 |", "./lgrhp bench closed-loop", path=page)
    results.update_section("evaluation", "Table I\n\n| x |", "./lgrhp evaluate", path=page)
    text = page.read_text()
    assert text.startswith(results.HEADER)
    assert text.index("<!-- BEGIN evaluation -->") < text.index("<!-- BEGIN closed-loop -->")
    assert "### Totals" in text  # the table file's heading, one level below the section's
    results.update_section("closed-loop", "| a |\n| --- |\n| 2 |", "./lgrhp bench closed-loop --cs2 2", path=page)
    text = page.read_text()
    assert "| 2 |" in text and "| 1 |" not in text and text.count("<!-- BEGIN closed-loop -->") == 1
    assert "Table I" in text and "`./lgrhp bench closed-loop --cs2 2`" in text


def test_a_run_into_another_folder_leaves_the_page_alone(tmp_path, monkeypatch):
    page = tmp_path / "results.md"
    monkeypatch.setattr(results, "RESULTS_FILE", page)
    monkeypatch.setitem(results.SECTIONS, "planner", ("Planner", tmp_path / "benchmarks" / "planner_bench.md"))
    results.publish("planner", "| p |", "./lgrhp bench planner", tmp_path / "elsewhere")
    assert not page.exists()
    results.publish("planner", "| p |", "./lgrhp bench planner", tmp_path / "benchmarks")
    assert "| p |" in page.read_text()


def test_the_messaging_benchmark_runs_both_modes_between_two_processes(tmp_path):
    """./lgrhp bench messaging, tiny: two real processes on a leased domain exchange states and
    commands typed and as bytes, and the table has each side's CPU per round trip."""
    import json

    from lgrhp_offline import bench_messaging

    assert bench_messaging.main(["--rounds", "200", "--warmup", "20", "--pairs", "1", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "messaging.json").read_text())
    assert [r["mode"] for r in data["runs"]] == ["typed", "bytes"]
    for run in data["runs"]:
        assert run["sim_cpu_us"] > 0 and run["controller_cpu_us"] > 0 and run["wall_us"] > 0, run
    assert "| median | bytes |" in (tmp_path / "messaging.md").read_text()


def test_rebuilding_the_page_keeps_every_sections_command(tmp_path):
    # ./lgrhp results rebuilds docs/results.md from the table files: every command the committed
    # page names (written there by each table's own run) must come back
    import re

    out = tmp_path / "results.md"
    assert results.main(["--out", str(out)]) == 0
    def commands(page: str) -> dict:
        sections = re.findall(r"<!-- BEGIN (\S+) -->(.*?)<!-- END \1 -->", page, re.S)
        return {name: m.group(1) for name, body in sections if (m := re.search(r"Produced by `([^`]+)`", body))}

    committed, rebuilt = commands(results.RESULTS_FILE.read_text()), commands(out.read_text())
    assert {"binding", "planner", "oracle"} <= set(committed)
    for name, command in committed.items():
        assert rebuilt.get(name) == command, name
