#!/usr/bin/env python3
"""report.html in headless Chromium.

For each output folder given: Chromium loads FOLDER/report.html from file:// (no network), and
  - no console message comes from the page, and its script ran to the end (<html data-viewer="webgl ...">,
    one entry per 3D view, every one of them drawn with WebGL);
  - every number the page tags with data-json="FILE#POINTER" is the number FILE holds there, and the
    page tags the numbers a reader looks for (per view the four sets and the deletions, per evaluation
    the paper's rows);
  - every picture it shows is a PNG in the folder, and it loads nothing from elsewhere;
  - its screenshot is not blank.
Without Chromium the test is skipped (exit 77), unless FACET_REQUIRE_CHROMIUM=1, where it fails.
"""
import argparse
import html.parser
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.parse

SKIP = 77

# Software WebGL (SwiftShader) reports its own performance notes through the console ("GPU stall due to
# ReadPixels" when the screenshot reads the canvas back); they are the driver's, not the page's.
DRIVER_NOTE = "GL Driver Message (OpenGL, Performance"


class Page(html.parser.HTMLParser):
    """What the dumped DOM holds: tagged numbers, pictures, links, scripts, the viewer mark."""

    def __init__(self):
        super().__init__()
        self.cells = []  # [source, text]
        self.images, self.links, self.external = [], [], []
        self.viewer = None
        self._open = []  # indices into cells still being read
        self._depth = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "html":
            self.viewer = a.get("data-viewer")
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        for key in ("src", "href"):
            value = a.get(key, "")
            if value.startswith(("http:", "https:", "//", "ftp:")):
                self.external.append(f"<{tag} {key}={value}>")
        if tag == "link" or (tag == "script" and "src" in a):
            self.external.append(f"<{tag}> loads {a.get('href') or a.get('src')}")
        if tag == "span" and "data-json" in a:
            self.cells.append([a["data-json"], ""])
            self._open.append(len(self.cells) - 1)

    def handle_endtag(self, tag):
        if tag == "span" and self._open:
            self._open.pop()

    def handle_data(self, data):
        for i in self._open:
            self.cells[i][1] += data


def resolve(doc, pointer):
    """RFC 6901."""
    value = doc
    for token in pointer.split("/")[1:] if pointer else []:
        token = token.replace("~1", "/").replace("~0", "~")
        value = value[int(token)] if isinstance(value, list) else value[token]
    return value


def agrees(text, value):
    """The page's text for a value of the file: a count for a list or object, a number to the decimals printed."""
    text = text.strip()
    if value is None:
        return text == "never"
    if isinstance(value, bool):
        return text == ("yes" if value else "no")
    if isinstance(value, (list, dict)):
        return text == str(len(value))
    try:
        shown = float(text)
    except ValueError:
        return False
    decimals = len(text.split(".")[1]) if "." in text else 0
    return math.isclose(shown, value, abs_tol=0.5 * 10 ** -decimals + 1e-9)


def expected_pointers(name, doc):
    """Sources the page must show: per view the sets and deletions, per evaluation the paper's rows."""
    out = set()

    def scenario(prefix, rec):
        for k in range(len(rec["views"])):
            for key in ("added", "validated", "removed", "occluded", "deleted", "deletions"):
                out.add(f"{name}#{prefix}/views/{k}/{key}")

    def evaluation(prefix):
        for key in ("residual", "ghost_faces", "missing_faces", "false_removals", "dynamic_faces", "static_faces"):
            out.add(f"{name}#{prefix}/mean_per_seed/{key}")
        for key in ("residual", "ghost_faces", "missing_faces", "false_removals"):
            out.add(f"{name}#{prefix}/total/{key}")

    if doc.get("format") == "facet.demo/1":
        for i, rec in enumerate(doc["scenarios"]):
            scenario(f"/scenarios/{i}", rec)
        evaluation("/evaluation")
        evaluation("/explore")
    elif doc.get("format") == "facet.eval/1":
        evaluation("")
    elif "views" in doc:
        scenario("", doc)
    return out


def run_chromium(chromium, page_url, shot, timeout_s):
    with tempfile.TemporaryDirectory(prefix="facet-chromium-") as profile:
        cmd = [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
               "--enable-logging=stderr", "--v=0", f"--user-data-dir={profile}", "--no-first-run",
               "--hide-scrollbars", "--window-size=1280,1600", f"--screenshot={shot}", "--dump-dom", page_url]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)


def check(folder, chromium, png_stats, timeout_s):
    errors = []
    folder = pathlib.Path(folder).resolve()
    report = folder / "report.html"
    if not report.is_file():
        return [f"{report}: not written"]
    with tempfile.TemporaryDirectory(prefix="facet-report-") as tmp:
        shot = pathlib.Path(tmp) / "shot.png"
        t0 = time.monotonic()
        try:
            done = run_chromium(chromium, report.as_uri(), shot, timeout_s)
        except subprocess.TimeoutExpired:
            return [f"chromium did not finish loading {report} within {timeout_s:.0f} s"]
        seconds = time.monotonic() - t0
        if done.returncode != 0:
            errors.append(f"chromium exited with {done.returncode}: {done.stderr[-2000:]}")
        console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line and DRIVER_NOTE not in line]
        errors += [f"console: {line}" for line in console]

        page = Page()
        page.feed(done.stdout)
        views = (page.viewer or "").split()
        if not views or any(v not in ("webgl", "none") for v in views):
            errors.append(f"the page's script did not draw every 3D view: <html data-viewer={page.viewer!r}>")

        files, checked = {}, 0
        shown = set()
        for source, text in page.cells:
            name, _, pointer = source.partition("#")
            if name not in files:
                try:
                    files[name] = json.loads((folder / name).read_text())
                except (OSError, ValueError) as e:
                    errors.append(f"{source}: cannot read {name}: {e}")
                    files[name] = None
            if files[name] is None:
                continue
            try:
                value = resolve(files[name], pointer)
            except (KeyError, IndexError, ValueError, TypeError):
                errors.append(f"{source}: no such value in {name}")
                continue
            if not agrees(text, value):
                errors.append(f"{source}: the page shows {text.strip()!r}, {name} holds {json.dumps(value)[:80]}")
            checked += 1
            shown.add(source)
        for name, doc in files.items():
            if doc is not None:
                missing = sorted(expected_pointers(name, doc) - shown)
                errors += [f"{p}: not on the page" for p in missing[:20]]
        if checked < 20:
            errors.append(f"only {checked} numbers on the page are tied to a JSON file")

        for src in page.images:
            path = folder / urllib.parse.unquote(src)
            if urllib.parse.urlparse(src).scheme or src.startswith("/"):
                errors.append(f"picture {src}: not relative to the folder")
            elif not path.is_file() or path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
                errors.append(f"picture {src}: no PNG at {path}")
        for href in page.links:
            if not href.startswith("#") and not (folder / urllib.parse.unquote(href)).is_file():
                errors.append(f"link {href}: no such file")
        errors += [f"loads from elsewhere: {e}" for e in page.external]

        if not shot.is_file():
            errors.append("no screenshot written")
        else:
            stats = json.loads(subprocess.run([png_stats, str(shot)], capture_output=True, text=True, check=True).stdout)
            if stats["colours"] < 32 or stats["background_share"] > 0.9:
                errors.append(f"the screenshot looks blank: {stats}")
        print(f"{report}: {checked} numbers against {', '.join(sorted(files))}, {len(page.images)} pictures, "
              f"3D views {page.viewer}; chromium {seconds:.1f} s")
    return errors


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--png-stats", required=True, help="the png_stats helper (tests/png_stats.cpp)")
    ap.add_argument("--chromium", help="the browser (default: chromium on PATH)")
    ap.add_argument("--timeout", type=float, default=90, help="seconds per page")
    ap.add_argument("folders", nargs="+", help="output folders holding report.html")
    args = ap.parse_args()
    chromium = args.chromium or shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        if os.environ.get("FACET_REQUIRE_CHROMIUM") == "1":
            print("FAIL: chromium not found, and FACET_REQUIRE_CHROMIUM=1 asks for it (apt-get install chromium)")
            return 1
        print("SKIPPED: chromium not found (apt-get install chromium, or make deps); FACET_REQUIRE_CHROMIUM=1 makes this a failure")
        return SKIP
    errors = []
    for folder in args.folders:
        errors += [f"{folder}: {e}" for e in check(folder, chromium, args.png_stats, args.timeout)]
    for e in errors:
        print("FAIL:", e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
