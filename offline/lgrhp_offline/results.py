"""``docs/results.md``: every current result in full, one section per benchmark or evaluation.

Each benchmark and evaluation command rewrites its own section (between ``<!-- BEGIN name -->``
and ``<!-- END name -->``) from the table it has just written, with the command that produced
it; the other sections stay as they are. ``./lgrhp results`` rebuilds the page from the
committed tables without re-running anything.
"""
from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from lgrhp_offline.paths import BENCHMARK_DIR, EVALUATION_DIR, INCREMENTAL_DIR, REPO, RESULTS_FILE

HEADER = """# Results

Every current result of the project in full. Each section is written by the command named in
it, from the table that command writes beside its data (so this page and the data never
disagree); `./lgrhp results` rebuilds the page from the committed tables. The README gives the
headline numbers; `CHANGELOG.md` tells what was tried on the way.
"""

#: the sections in page order: name -> (title, the table file it is built from)
SECTIONS = {
    "notes": ("What the results say (with the command behind each)", REPO / "benchmarks" / "results_notes.md"),
    "evaluation": ("Offline evaluation: the paper's Tables I-V (held-out terrains)", EVALUATION_DIR / "tables.md"),
    "incremental-CS2": ("Incremental training, CS2 (Table VI)", INCREMENTAL_DIR / "CS2" / "table_vi.md"),
    "incremental-CS2-any": ("Incremental training, CS2-any (Table VI)", INCREMENTAL_DIR / "CS2-any" / "table_vi.md"),
    "incremental-CS1": ("Incremental training, CS1 (Table VI)", INCREMENTAL_DIR / "CS1" / "table_vi.md"),
    "binding": ("What binds on the outward large slopes (CS2-any, beyond the paper)", EVALUATION_DIR / "binding_outward.md"),
    "planner": ("Planner benchmark: TO solve time against the budget", BENCHMARK_DIR / "planner_bench.md"),
    "closed-loop": ("Closed loop through the graph (held-out terrains)", BENCHMARK_DIR / "closed_loop.md"),
    "physics": ("Plans judged by physics: the loop in one process (./lgrhp physics)", BENCHMARK_DIR / "physics" / "README.md"),
    "soak": ("Soak: one graph, many episodes (memory and file descriptors per node)", BENCHMARK_DIR / "soak.md"),
    "soak-sim": ("Soak with the simulator: one closed-loop graph, many episodes", BENCHMARK_DIR / "soak_sim.md"),
    "bags": ("Bag tools against bag size (bag info, bag play)", BENCHMARK_DIR / "bags.md"),
    "oracle": ("Oracle inference time per cycle", BENCHMARK_DIR / "oracle.md"),
    "controller": ("Controller tick in one process", BENCHMARK_DIR / "controller.md"),
    "messaging": ("Simulator <-> controller messaging (typed messages against the byte codec)", BENCHMARK_DIR / "messaging.md"),
}


def _demote(markdown: str) -> str:
    """Headings one level down (a table file's ``#`` becomes this page's ``###``), paths as links
    relative to ``docs/``."""
    return re.sub(r"^(#+) ", lambda m: "#" * (len(m.group(1)) + 2) + " ", markdown.strip(), flags=re.M)


def section_text(name: str, body: str, command: str | None = None) -> str:
    title, source = SECTIONS[name]
    source_rel = source.relative_to(REPO) if source.is_relative_to(REPO) else source
    lines = [f"<!-- BEGIN {name} -->", f"## {title}", ""]
    if command:
        lines += [f"Produced by `{command}`; the table file: `{source_rel}`.", ""]
    else:
        lines += [f"From `{source_rel}`.", ""]
    return "\n".join(lines + [_demote(body), f"<!-- END {name} -->"])


def update_section(name: str, body: str, command: str | None = None, path: Path = RESULTS_FILE) -> None:
    """Rewrite one section of the results page (created if missing), the others untouched."""
    text = path.read_text() if path.exists() else HEADER
    new = section_text(name, body, command)
    pattern = re.compile(rf"<!-- BEGIN {re.escape(name)} -->.*?<!-- END {re.escape(name)} -->", re.S)
    if pattern.search(text):
        text = pattern.sub(lambda _: new, text)
    else:
        # in page order: before the first section that comes after this one
        later = [n for n in list(SECTIONS)[list(SECTIONS).index(name) + 1:] if f"<!-- BEGIN {n} -->" in text]
        if later:
            at = text.index(f"<!-- BEGIN {later[0]} -->")
            text = text[:at] + new + "\n\n" + text[at:]
        else:
            text = text.rstrip() + "\n\n" + new + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


#: the command of a section whose table file records none (the binding analysis keeps a list, the
#: planner benchmark a JSON-lines file)
UNRECORDED_COMMANDS = {"binding": "./lgrhp binding", "planner": "./lgrhp bench planner"}


def _recorded_command(source: Path) -> str | None:
    """The command a table file's data records: its own ``<stem>.json`` (a benchmark's, the binding
    analysis's), the evaluation's ``results.json`` beside its ``tables.md``, or a first line that is
    the command in backticks (the closed-loop table)."""
    records = [source.with_suffix(".json")] + ([source.with_name("results.json")] if source.name == "tables.md" else [])
    for record in records:
        try:
            data = json.loads(record.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and data.get("command"):
            return data["command"]
    first = source.read_text().split("\n", 1)[0].strip()
    if first.startswith("`./lgrhp ") and first.endswith("`"):
        return first.strip("`")
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./lgrhp results", description="rebuild docs/results.md from the committed tables")
    parser.add_argument("--out", type=Path, default=RESULTS_FILE)
    args = parser.parse_args(argv)
    args.out.write_text(HEADER)
    for name, (_, source) in SECTIONS.items():
        if source.exists():
            command = _recorded_command(source) or UNRECORDED_COMMANDS.get(name)
            update_section(name, source.read_text(), command, path=args.out)
        else:
            print(f"results: no {source} (skipped)")
    print(f"wrote {args.out}")
    return 0


def write_table(name: str, table: str, command: str, out_dir: Path, data: dict) -> None:
    """Print a benchmark's table, write it to ``<out_dir>/<stem>.md`` (the section's table file's
    name) and ``data`` (with the command) to ``<stem>.json``, and update its section of
    docs/results.md (see :func:`publish`)."""
    import json

    stem = SECTIONS[name][1].stem
    print(table)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{stem}.md").write_text(table + "\n")
    (out_dir / f"{stem}.json").write_text(json.dumps({"command": command, **data}, indent=1) + "\n")
    publish(name, table, command, out_dir)


def publish(name: str, body: str, command: str | None, out_dir: Path) -> None:
    """Update the page's section when a command wrote its table to the committed place (a run
    into another ``--out`` folder, e.g. a test's, leaves the page alone)."""
    if Path(out_dir).resolve() == SECTIONS[name][1].parent.resolve():
        update_section(name, body, command, path=RESULTS_FILE)
