"""Builds the compiled QP functions of the three contact modes into the cache, in parallel
(``python -m lgrhp_controller.build_qp_functions``; ``./lgrhp setup`` runs it): see
:mod:`lgrhp_controller.qp_function`."""
from __future__ import annotations

import os
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from lgrhp_controller.qp_function import CONTACT_MODES, CompileError, build, cache_dir, compile_library, generate
from lgrhp_controller.tsid import WholeBodyController


def main() -> None:
    """Build the compiled QP functions of the three contact modes into the cache, in parallel."""
    wbc = WholeBodyController()
    with tempfile.TemporaryDirectory() as tmp:
        builds = [generate(build(wbc, stance)[0], Path(tmp)) for stance in CONTACT_MODES]
        todo = [(source, library) for source, library in builds if not library.exists()]
        try:
            with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
                list(pool.map(lambda job: compile_library(*job), todo))
        except CompileError as exc:
            print(f"lgrhp_controller: {exc}; the controller's QP functions will run interpreted", file=sys.stderr)
            sys.exit(1)
    print(f"QP functions of {len(CONTACT_MODES)} contact modes in {cache_dir()} ({len(todo)} built)", file=sys.stderr)


if __name__ == "__main__":
    main()
