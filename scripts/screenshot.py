"""The README's picture of the replay: the demo's recording at its start, middle and end.

Usage: python scripts/screenshot.py [out/demo/replay.html] [docs/replay.png] [T1,T2,T3]
(the times, s; default start, middle and end). Made with the test tooling
(:mod:`bpfps.viz.browser`: headless Chromium, nothing fetched).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from PIL import Image

from bpfps.viz import browser


def main(html: Path, png: Path, times=("start", "middle", "end"), width=640, height=480) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        shots = browser.screenshots(html, list(times), tmp, width, height)
        if browser.offending_requests(shots.requests, html):
            raise SystemExit(f"{html} made requests: {shots.requests}")
        frames = [Image.open(p).convert("RGB") for p in shots.pngs]
        strip = Image.new("RGB", (width * len(frames), height))
        for k, frame in enumerate(frames):
            strip.paste(frame, (k * width, 0))
        png.parent.mkdir(parents=True, exist_ok=True)
        strip.save(png, optimize=True)
    print(f"wrote {png}")
    return png


if __name__ == "__main__":
    args = [Path(a) for a in sys.argv[1:3]]
    paths = args + [Path("out/demo/replay.html"), Path("docs/replay.png")][len(args) :]
    times = [float(t) for t in sys.argv[3].split(",")] if len(sys.argv) > 3 else None
    main(*paths, *([times] if times else []))
