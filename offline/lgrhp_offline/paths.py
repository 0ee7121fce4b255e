"""Where the offline pipelines read and write the project's data (all inside the repository,
committed): the oracle's data set, evaluation and incremental runs under ``oracle_node/data/``,
benchmark tables under ``benchmarks/``, the results page ``docs/results.md``."""
from __future__ import annotations

import os
from pathlib import Path

#: the repository (``./lgrhp`` sets LGRHP_ROOT; an editable install finds it from this file)
REPO = Path(os.environ.get("LGRHP_ROOT", Path(__file__).resolve().parents[2]))
ORACLE_DATA_DIR = REPO / "oracle_node" / "data"
DATASET_DIR = ORACLE_DATA_DIR / "dataset"
EVALUATION_DIR = ORACLE_DATA_DIR / "evaluation"
INCREMENTAL_DIR = ORACLE_DATA_DIR / "incremental"
TEST_TERRAINS_DIR = ORACLE_DATA_DIR / "test_terrains"
BENCHMARK_DIR = REPO / "benchmarks"
RESULTS_FILE = REPO / "docs" / "results.md"
