"""Regenerate the figures of README.md and docs/ that are not made by `pamjoint reproduce`:

    python tools/figures.py [explorer]

docs/figures/explorer.png (the joint page of `pamjoint explore` in headless chromium at
the paper's setting; `explorer` alone makes only this one), docs/figures/joint.gif (two
periods of the paper's cycle, animated), docs/figures/walk.png (a walk of the pneumatic
walker, 12 steps from its level-ground gait) and docs/figures/walker_map.png (its gaits
over the pulse's rise and width). The paper's figures (fig2, fig4, fig5) and
pneumatics.png, envelope.png are copied from a `pamjoint reproduce` run.
"""

import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

import pamjoint as pj
from pamjoint import walking
from pamjoint.report import reproduce

FIGURES = Path(__file__).resolve().parent.parent / "docs" / "figures"


def explorer(path=FIGURES / "explorer.png") -> None:
    """The joint page at the paper's setting, once its figures and map are drawn."""
    import time

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    from pamjoint.explore.server import Background

    options = webdriver.ChromeOptions()
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1500,1280"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    try:
        with Background() as url:
            driver.get(url)
            time.sleep(15)  # the map (atlas and envelope) and a few animation frames
            driver.save_screenshot(str(path))
    finally:
        driver.quit()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    explorer()
    if argv == ["explorer"]:
        return 0
    cycle = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))  # the paper's point
    cycle.animate(FIGURES / "joint.gif", periods=2, overwrite=True)
    walk = walking.simulate_walk(walking.PneumaticWalker(), 12)
    walk.plot(save=FIGURES / "walk.png", overwrite=True)
    ds = pj.atlas(
        None,
        np.linspace(0.25e5, 3e5, 23),
        np.linspace(0.02, 0.25, 24),
        walker=walking.PneumaticWalker(),
    )
    pj.plotting.save_figure(
        pj.plotting.plot_gait_map(ds), FIGURES / "walker_map.png", overwrite=True
    )
    with tempfile.TemporaryDirectory() as tmp:
        reproduce(Path(tmp) / "out", echo=lambda *a: None)
        for name in ("fig2.png", "fig4.png", "fig5.png", "pneumatics.png", "envelope.png"):
            shutil.copy(Path(tmp) / "out" / name, FIGURES / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
