"""Regenerate the viewer screenshots in docs/screenshots/ (one or two per panel).

    .venv/bin/python docs/make_screenshots.py [--data DIR]

Without ``--data`` it builds a fresh archive in a temporary folder: the thesis study
(examples/thesis_study.yaml, six rides) and the thesis ensemble cut to 200 realizations per case
(examples/thesis_ensemble.yaml), run in this process by the workers' own task loop. Then it
serves the viewer, drives it in Debian's headless Chromium (web/headless.py) and saves what each
panel shows. Takes about a minute on two cores.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "screenshots"
EXAMPLES = ROOT / "examples"
VIEWPORT = {"width": 1500, "height": 1000}
ENSEMBLE_REALIZATIONS = 200


def build_archive(data_dir: Path) -> None:
    from archive.execute import work
    from archive.reduce import reduce
    from archive.settings import ArchiveSettings
    from archive.store import Archive
    from archive.submission import submit
    from solver.study.spec import StudySpec

    archive = Archive.open(ArchiveSettings(data_dir=data_dir))
    try:
        for name, realizations in (("thesis_study.yaml", None), ("thesis_ensemble.yaml", ENSEMBLE_REALIZATIONS)):
            doc = yaml.safe_load((EXAMPLES / name).read_text())
            if realizations:
                doc["realizations"] = realizations
                doc["name"] = f"{doc['name']}-{realizations}"
            text = yaml.safe_dump(doc, sort_keys=False)
            study, _ = submit(archive, StudySpec.model_validate(doc), text, base_dir=EXAMPLES)
            work(archive, study_id=study.id)
            reduce(archive, study.id)
    finally:
        archive.close()


def shoot(url: str) -> list[Path]:
    from web import headless

    OUT.mkdir(parents=True, exist_ok=True)
    saved = []

    def save(page, name: str) -> None:
        page.wait_for_timeout(800)
        path = OUT / f"{name}.png"
        page.screenshot(path=str(path))
        saved.append(path)

    with headless.chromium() as browser:
        page = headless.open_viewer(browser, url, viewport=VIEWPORT)
        headless.wait_for_node(page, "/model/structure")
        headless.dismiss_webgl_notice(page)
        save(page, "model")

        headless.open_tab(page, "Modes")
        headless.choose(page, "Mode", next(o for o in _options(page, "Mode") if o.startswith("2:")))
        headless.wait_for_node(page, "/modes/shape/f00/surface")
        save(page, "modes")

        headless.open_tab(page, "Ride")
        headless.choose(page, "Study", next(o for o in _options(page, "Study") if "thesis (" in o))
        headless.choose(page, "Case", next(o for o in _options(page, "Case") if o.startswith("case 4:")))
        page.get_by_text("Slipper forces F").first.wait_for(timeout=60_000)
        save(page, "ride")
        page.get_by_text("Modal accelerations").first.scroll_into_view_if_needed()
        save(page, "ride-accelerations")

        headless.open_tab(page, "Deformation")
        headless.choose(page, "Load case", next(o for o in _options(page, "Load case") if "A1" in o))
        headless.wait_for_node(page, "/deformation/shape/panels")
        save(page, "deformation")

        headless.open_tab(page, "Study")
        headless.choose(page, "Study", next(o for o in _options(page, "Study") if "ensemble" in o))
        headless.choose(page, "Result", "strain energy (Table 3)")
        page.get_by_text("against k").first.wait_for(timeout=60_000)
        save(page, "study")
        page.get_by_text("Exceedance:").first.scroll_into_view_if_needed()
        save(page, "study-distribution")

        headless.open_tab(page, "New study")
        headless.type_into(page, "Study name", "screenshot study")
        headless.type_into(page, "Slipper stiffness k [lbf/in]", "480000, 1920000")
        headless.type_into(page, "Duration t_f [s]", "0.2")
        headless.press(page, "Submit study")
        page.get_by_text(re.compile(r"Job .*: (succeeded|failed)")).filter(visible=True).first.wait_for(timeout=180_000)
        save(page, "new-study")
    return saved


def _options(page, label: str) -> list[str]:
    """The options of a dropdown (opened and closed again)."""
    from web import headless

    headless.field(page, label).click()
    options = page.get_by_role("option").all_inner_texts()
    page.keyboard.press("Escape")
    return options


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", help="an existing archive to show (default: build one in a temporary folder)")
    args = parser.parse_args(argv)
    from web.app import Viewer
    from web.backend.local import LocalBackend

    with tempfile.TemporaryDirectory() as tmp:
        data = Path(args.data) if args.data else Path(tmp) / "archive"
        if not args.data:
            print("building the archive (thesis study, thesis ensemble at 200 realizations) …", flush=True)
            build_archive(data)
        viewer = Viewer(LocalBackend(data), port=0, verbose=False)
        try:
            for path in shoot(viewer.url):
                print(path.relative_to(ROOT))
        finally:
            viewer.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
