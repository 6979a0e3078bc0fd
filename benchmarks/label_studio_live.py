"""Live check of the Label Studio round trip against a real server on 127.0.0.1.

Starts Label Studio from LABEL_STUDIO (an executable; default: ``label-studio`` on PATH) with a
scratch data folder, creates a project with pix2grasp's labelling config, serves the images as
local files, imports the tasks through the API, turns the predictions into annotations through the
API (one image accepted as it is, one with a suggestion edited, one with a suggestion rejected and a
rectangle added), exports the project, converts the export back and compares.

    python -m venv /tmp/ls && /tmp/ls/bin/pip install "label-studio>=1.23" "sentry-sdk<3"
    LABEL_STUDIO=/tmp/ls/bin/label-studio python benchmarks/label_studio_live.py ANNOTATIONS OUT

ANNOTATIONS is any rectangle table with images (``annotate``'s ``annotations.parquet``).
Prints what came back and exits non-zero when the round trip is not exact.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

from pix2grasp.datasets import convert, read_table
from pix2grasp.datasets.label_studio import label_studio_to_corners
from pix2grasp.datasets.tables import CORNER_COLUMNS

TOKEN = "pix2grasp-live-check-token"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A Label Studio server of its own, with a legacy API token enabled for its one organisation."""

    def __init__(self, exe: str, data_dir: Path, files_root: Path):
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {**os.environ, "LABEL_STUDIO_LOCAL_FILES_SERVING_ENABLED": "true",
               "LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT": str(files_root), "LABEL_STUDIO_DISABLE_SIGNUP_WITHOUT_LINK": "true"}
        self.log = open(data_dir / "server.log", "w")
        self.proc = subprocess.Popen(
            [exe, "start", "--no-browser", "--host", "127.0.0.1", "--port", str(self.port), "--data-dir", str(data_dir),
             "--username", "reviewer@example.com", "--password", "pix2grasp-live", "--user-token", TOKEN,
             "--enable-legacy-api-token"], env=env, stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"Label Studio exited ({self.proc.returncode}); see {data_dir / 'server.log'}")
            try:
                self.call("GET", "/api/projects")
                return
            except (OSError, RuntimeError):
                time.sleep(1)
        raise RuntimeError("Label Studio did not answer within 240 s")

    def call(self, method: str, path: str, body=None):
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(self.url + path, data=data, method=method,
                                     headers={"Authorization": f"Token {TOKEN}", "Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                text = r.read().decode()
        except urllib.error.HTTPError as err:
            raise RuntimeError(f"{method} {path}: HTTP {err.code}: {err.read().decode()[:2000]}") from None
        return json.loads(text) if text else None

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


def _review(task_index: int, result: list[dict], width: int, height: int) -> list[dict]:
    """What the reviewer does: keep the first image's suggestions, edit the second's first one, delete the
    third's first one and draw one of their own there."""
    result = [{k: v for k, v in r.items() if k != "score"} for r in result]
    if task_index == 1 and result:
        result[0]["value"]["x"] += 1.5
        result[0]["value"]["rotation"] = (result[0]["value"]["rotation"] + 15.0) % 360
    if task_index == 2:
        result = result[1:]
        result.append({"id": "added0001", "from_name": "grasp", "to_name": "image", "type": "rectanglelabels",
                       "original_width": width, "original_height": height, "image_rotation": 0,
                       "value": {"x": 45.0, "y": 40.0, "width": 8.0, "height": 3.0, "rotation": 120.0,
                                 "rectanglelabels": ["grasp"]}})
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("annotations")
    ap.add_argument("out")
    ap.add_argument("--tasks", type=int, default=3, help="Tasks to review (the first ones, at least 3).")
    ap.add_argument("--keep-running", action="store_true", help="Leave the server up (for a screenshot).")
    args = ap.parse_args()
    exe = os.environ.get("LABEL_STUDIO") or shutil.which("label-studio")
    if not exe:
        print("label-studio not found: set LABEL_STUDIO or put it on PATH", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists():
        shutil.rmtree(out)
    (out / "ls-data").mkdir(parents=True)
    table = read_table(args.annotations)
    root = Path(dict(table.schema.metadata)[b"root"].decode())
    project_files = convert(args.annotations, out / "project", to="label-studio")
    print(f"tasks: {project_files['tasks']}, predicted rectangles: {project_files['predictions']}")
    t0 = time.monotonic()
    server = Server(exe, out / "ls-data", root.resolve().parent)
    print(f"Label Studio up at {server.url} in {time.monotonic() - t0:.0f} s "
          f"(version {server.call('GET', '/api/version').get('release')})")
    try:
        config = (out / "project" / "config.xml").read_text()
        project = server.call("POST", "/api/projects", {"title": "pix2grasp review", "label_config": config})
        server.call("POST", "/api/storages/localfiles", {"project": project["id"], "path": str(root),
                                                         "title": "images", "use_blob_urls": False})
        tasks = json.loads((out / "project" / "tasks.json").read_text())
        imported = server.call("POST", f"/api/projects/{project['id']}/import", tasks)
        print(f"imported {imported.get('task_count')} tasks, {imported.get('prediction_count')} predictions "
              f"into project {project['id']}")
        listed = server.call("GET", f"/api/tasks?project={project['id']}&page_size=1000&fields=all")
        listed = listed["tasks"] if isinstance(listed, dict) else listed
        image_ok = urllib.request.urlopen(urllib.request.Request(
            server.url + listed[0]["data"]["image"], headers={"Authorization": f"Token {TOKEN}"}), timeout=30).status
        print(f"first task's image served by Label Studio: HTTP {image_ok}")
        for k, task in enumerate(sorted(listed, key=lambda t: t["id"])[: args.tasks]):
            full = server.call("GET", f"/api/tasks/{task['id']}")
            pred = full["predictions"][0]
            w, h = pred["result"][0]["original_width"], pred["result"][0]["original_height"]
            server.call("POST", f"/api/tasks/{task['id']}/annotations",
                        {"result": _review(k, pred["result"], w, h), "parent_prediction": pred["id"],
                         "was_cancelled": False})
        export = server.call("GET", f"/api/projects/{project['id']}/export?exportType=JSON")
        (out / "export.json").write_text(json.dumps(export, indent=1))
        print(f"exported {len(export)} tasks, {sum(bool(t.get('annotations')) for t in export)} with annotations "
              f"-> {out / 'export.json'}")
    finally:
        if not args.keep_running:
            server.close()
    back = convert(out / "export.json", out / "reviewed")
    print(f"converted back: {back['reviewed']} reviewed images; {back['reviews']}; acceptance {back['acceptance']:.1%}")
    rows = read_table(back["table"]).to_pylist()
    src = {(r["image_id"], r["rect_index"]): r for r in table.to_pylist()}
    worst = 0.0
    for r in rows:
        if r["review"] == "accepted":
            want = np.array([src[(r["source_image_id"], r["prediction"])][c] for c in CORNER_COLUMNS]).reshape(4, 2)
            got = np.array([r[c] for c in CORNER_COLUMNS]).reshape(4, 2)
            worst = max(worst, min(np.abs(got - want).max(), np.abs(got - np.roll(want, 2, axis=0)).max()))
    edited = [r for r in rows if r["review"] == "edited"]
    exported = {t["data"]["pix2grasp_image_id"]: t for t in export}
    edit_error = 0.0
    for r in edited:
        region = next(a for a in exported[r["source_image_id"]]["annotations"][-1]["result"]
                      if a["value"]["rectanglelabels"] == ["grasp"] and a["id"].startswith("p2g_")
                      and int(a["id"][4:]) == r["prediction"])
        v = region["value"]
        person = label_studio_to_corners([[v["x"], v["y"], v["width"], v["height"], v["rotation"]]],
                                         region["original_width"], region["original_height"])[0]
        got = np.array([r[c] for c in CORNER_COLUMNS]).reshape(4, 2)
        edit_error = max(edit_error, min(np.abs(got - person).max(), np.abs(got - np.roll(person, 2, axis=0)).max()))
        print(f"edited {r['image_id']} #{r['prediction']}: centre moved {r['centre_shift_px']:.2f} px, "
              f"turned {r['angle_change_deg']:.2f} deg")
    print(f"accepted predictions: largest corner difference {worst:.2e} px; "
          f"edited rectangles vs the person's geometry: {edit_error:.2e} px")
    ok = worst < 1e-6 and edit_error < 1e-6 and back["reviews"]["edited"] >= 1 and back["reviews"]["added"] >= 1 \
        and back["reviews"]["rejected"] >= 1
    print("round trip exact" if ok else "ROUND TRIP NOT EXACT")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
