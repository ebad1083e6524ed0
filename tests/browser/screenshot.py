"""The README's dashboard screenshot: a campaign submitted from the form, run to the end.

    .venv/bin/python tests/browser/screenshot.py --out docs/dashboard.png

starts `ascent serve --with-worker` on a free port with its data in a temporary directory,
submits `--cases` cases of the thesis preset with `--methods` from the dashboard's form in
headless Chromium (the machinery of the browser test, `browserlib`), waits until the campaign
page shows "done", all its plots and the verdict panels, and saves the page. Prints the
campaign's wall time.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: servers

from browserlib import (  # noqa: E402
    campaign_from_form,
    chromium,
    wait_finished,
    wait_plots_loaded,
    wait_verdict_panels,
)
from servers import AscentServer  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/dashboard.png"))
    ap.add_argument("--cases", type=int, default=24)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--methods", default="optimize,pc,openloop")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--width-px", type=int, default=1400)
    ap.add_argument("--timeout-s", type=float, default=1800.0)
    args = ap.parse_args()
    with (
        tempfile.TemporaryDirectory() as tmp,
        chromium() as browser,
        AscentServer(Path(tmp), with_worker=True, workers=args.workers) as srv,
    ):
        page = browser.new_page(viewport={"width": args.width_px, "height": 1000})
        fields = {
            "name": f"thesis preset, {args.cases} cases",
            "cases": args.cases,
            "seed": args.seed,
        }
        t0 = time.perf_counter()
        cid = campaign_from_form(page, srv.url, fields=fields, methods=args.methods.split(","))
        status = wait_finished(page, args.timeout_s)
        wall_s = time.perf_counter() - t0
        wait_plots_loaded(page)
        wait_verdict_panels(page)
        page.wait_for_timeout(500)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(args.out), full_page=True)
    print(
        f"campaign {cid}: {status}, {args.cases} cases x {args.methods} in {wall_s:.0f} s "
        f"with {args.workers} workers; screenshot {args.out}"
    )
    return 0 if status == "done" else 1


if __name__ == "__main__":
    sys.exit(main())
