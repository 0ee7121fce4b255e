"""Builds the compiled QP functions of the three contact modes and the compiled tick into the
cache, in parallel (``python -m lgrhp_controller.build_qp_functions``; ``./lgrhp setup`` runs it):
see :mod:`lgrhp_controller.qp_function` and :mod:`lgrhp_controller.native_tick`."""
from __future__ import annotations

import os
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from lgrhp_controller import native_tick
from lgrhp_controller.qp_function import CONTACT_MODES, CompileError, build, cache_dir, compile_library, generate
from lgrhp_controller.tsid import WholeBodyController


def main() -> None:
    """Build the compiled QP functions of the three contact modes and the compiled tick into the
    cache, in parallel (the tick, the longest, first)."""
    wbc = WholeBodyController()
    tick_built = not native_tick.library_path().exists()
    with tempfile.TemporaryDirectory() as tmp:
        builds = [generate(build(wbc, stance)[0], Path(tmp)) for stance in CONTACT_MODES]
        todo = [(source, library) for source, library in builds if not library.exists()]
        with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
            tick = pool.submit(native_tick.build_library)
            try:
                list(pool.map(lambda job: compile_library(*job), todo))
            except CompileError as exc:
                print(f"lgrhp_controller: {exc}; the controller's QP functions will run interpreted", file=sys.stderr)
                sys.exit(1)
            try:
                tick.result()
            except CompileError as exc:
                print(f"lgrhp_controller: {exc}; the controller's tick will run in Python", file=sys.stderr)
                sys.exit(1)
    print(f"QP functions of {len(CONTACT_MODES)} contact modes and the compiled tick in {cache_dir()} "
          f"({len(todo) + tick_built} built)", file=sys.stderr)


if __name__ == "__main__":
    main()
