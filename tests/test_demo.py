import json
from dataclasses import replace

import pyarrow.parquet as pq
import pytest

from click.testing import CliRunner

from pix2grasp.datasets.problems import InputError
from pix2grasp.demo import DemoConfig, run_demo


def test_the_whole_pipeline_end_to_end(tmp_path):
    lines = []
    s = run_demo(tmp_path / "demo", DemoConfig.tiny(), progress=False, echo=lines.append)
    st = s["stages"]
    assert st["scenes"]["images"] == 16
    assert st["train"]["step"] == 6
    # Every held-out image was annotated and scored, and the scores are counts of those images.
    held = sorted(p.name for p in (tmp_path / "demo" / "heldout").glob("pcd*r.png"))
    ev = st["evaluate"]
    assert st["annotate"]["images"] == ev["images"] == len(held) >= 1
    assert ev["accuracy"] == ev["correct"] / ev["images"]
    assert ev["accuracy"] >= ev["pix2pix_accuracy"]  # the fallback only adds labels to images Pix2Pix left bare
    assert st["calibrate"]["truth_position_error"] < 0.005 and st["calibrate"]["n"] == 40
    # The check saw exactly the labels annotate wrote, and gave each one reason.
    table = pq.read_table(tmp_path / "demo" / "annotate" / "annotations.parquet").to_pylist()
    chk = st["check"]
    assert chk["labels"] == sum(r["status"] == "ok" for r in table) == st["annotate"]["labels"]
    assert sum(chk["reasons"].values()) == chk["labels"] and chk["feasible"] == chk["reasons"].get("ok", 0)
    index = (tmp_path / "demo" / "index.html").read_text()
    for link in ("scenes/preview.png", "annotate/index.html", "check/report.html", "training.png", "run/samples/step_",
                 "mistakes.png"):
        assert link in index
    assert (tmp_path / "demo" / "mistakes.png").is_file()
    assert json.loads((tmp_path / "demo" / "summary.json").read_text())["stages"]["scenes"]["images"] == 16
    assert any(line.startswith("[check]") for line in lines)


def test_demo_command_reuses_a_checkpoint(tmp_path):
    run_demo(tmp_path / "first", DemoConfig.tiny(), progress=False, echo=lambda _: None)
    from pix2grasp import demo as demo_module

    original = demo_module.DemoConfig.quick
    demo_module.DemoConfig.quick = classmethod(lambda cls: DemoConfig.tiny())
    try:
        r = CliRunner().invoke(__import__("pix2grasp.cli", fromlist=["main"]).main,
                               ["demo", str(tmp_path / "again"), "--quick", "--checkpoint",
                                str(tmp_path / "first" / "run" / "best.pt")])
    finally:
        demo_module.DemoConfig.quick = original
    assert r.exit_code == 0, r.output
    assert "accuracy on held-out objects" in r.output and "feasible on the Baxter" in r.output
    # A folder keeps one demo: other sizes, or another model, would resume from its scenes, pairs and run (a model
    # trained on other scenes, perhaps on this split's held-out objects). Refused before any work, naming the change.
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    with pytest.raises(InputError, match=r"steps 6 -> 9, save_every 3 -> 9"):
        run_demo(tmp_path / "first", replace(DemoConfig.tiny(), steps=9, save_every=9), progress=False,
                 echo=lambda _: None)
    with pytest.raises(InputError, match="checkpoint None -> "):
        run_demo(tmp_path / "first", DemoConfig.tiny(), tmp_path / "first" / "run" / "best.pt", progress=False,
                 echo=lambda _: None)
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
