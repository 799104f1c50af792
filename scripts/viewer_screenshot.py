"""Screenshot of the Rerun web viewer with the default blueprint, for docs/observability.md.

Starts ``python -m twin.run --serve`` (the paper-sim ASMCU run unless other run options are
given after ``--``), opens the printed viewer URL in headless Chromium (Debian's ``chromium``
package; ``apt-get install chromium``), waits for the recording to load and saves a PNG.

    pip install -e '.[docs]' && python scripts/viewer_screenshot.py [--out docs/figures/viewer.png]

Chromium is driven with Playwright (``executable_path``: the system browser, no download).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from twin.paper.markdown import DOCS

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]
"""Headless on a machine without a GPU and without a network beyond localhost."""


def _serve(run_args: list[str], grpc_port: int, web_port: int, timeout_s: float) -> tuple[subprocess.Popen, str]:
    cmd = [sys.executable, "-m", "twin.run", "--serve", "--grpc-port", str(grpc_port), "--web-port", str(web_port),
           *run_args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url, deadline = None, time.monotonic() + timeout_s
    for line in proc.stdout:
        print(line, end="")
        if line.startswith("Rerun web viewer: "):
            url = line.split(": ", 1)[1].strip()
        if "serving the recording" in line:
            break
        if time.monotonic() > deadline:
            break
    if url is None or proc.poll() is not None:
        proc.kill()
        raise SystemExit("viewer_screenshot: the run did not start serving (see its output above)")
    return proc, url


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DOCS / "figures" / "viewer.png")
    p.add_argument("--chromium", default=os.environ.get("CHROMIUM", shutil.which("chromium") or "/usr/bin/chromium"))
    p.add_argument("--wait", type=float, default=30.0, help="seconds to let the viewer load and stream (default 30)")
    p.add_argument("--size", default="1600x1000", help="window size WxH (default 1600x1000)")
    p.add_argument("--grpc-port", type=int, default=9886)
    p.add_argument("--web-port", type=int, default=9100)
    p.add_argument("run_args", nargs="*", help="options passed to twin.run (after --)")
    args = p.parse_args(argv)
    if not Path(args.chromium).exists():
        raise SystemExit(f"viewer_screenshot: no Chromium at {args.chromium} (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    width, height = (int(v) for v in args.size.split("x"))
    proc, url = _serve(args.run_args, args.grpc_port, args.web_port, timeout_s=300)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=args.chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            time.sleep(args.wait)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.out))
            browser.close()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
