"""Picture of the 3D replay for the docs: records a scripted 2 h_t climb, serves it on
127.0.0.1, opens it in headless Chromium (Debian's chromium and chromedriver, software
WebGL) at simulated time ``--time`` and writes a PNG screenshot.

    .venv/bin/python tools/replay_screenshot.py --out docs/replay.png
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/replay.png"))
    parser.add_argument("--rise", type=float, default=2.0, help="rise in h_t (default 2)")
    parser.add_argument("--time", type=float, default=25.0, help="simulated s (default 25)")
    parser.add_argument("--size", default="1100,700", help="window size W,H (default 1100,700)")
    args = parser.parse_args()
    browser, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if browser is None or driver is None:
        parser.error("needs Debian's chromium and chromium-driver (apt-get install ...)")
    os.environ.setdefault("SE_OFFLINE", "true")
    os.environ.setdefault("SE_AVOID_STATS", "true")
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    from cricket_gym.replay import load_recording
    from cricket_gym.replay.cli import record_climb
    from cricket_gym.replay.viewer import ReplayServer

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "climb.npz"
        record_climb(args.rise, 0.6, 1, path)
        server = ReplayServer(load_recording(path), port=0)
        opts = Options()
        opts.binary_location = browser
        for a in (
            "--headless=new",
            "--no-sandbox",
            "--disable-dev-shm-usage",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            f"--window-size={args.size}",
            "--force-device-scale-factor=1",
        ):
            opts.add_argument(a)
        drv = webdriver.Chrome(options=opts, service=Service(driver))
        try:
            drv.get(server.url)
            deadline = time.monotonic() + 60
            while not server.server.get_clients() and time.monotonic() < deadline:
                time.sleep(0.2)
            time.sleep(5)
            # Close the page's notice that WebGL runs in software (no GPU here).
            drv.execute_script(
                "document.querySelectorAll('.mantine-Notification-closeButton')"
                ".forEach(b => b.click());"
            )
            server.seek(args.time)
            time.sleep(5)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            drv.save_screenshot(str(args.out))
        finally:
            drv.quit()
            server.close()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
