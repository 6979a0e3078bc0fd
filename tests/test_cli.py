"""Every command through click, as a user types it; every option says what it does."""

import json
import re

import click
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from pix2grasp.cli import main
from pix2grasp.generators.pix2pix.config import TrainConfig


def _ok(args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r.output


def test_every_option_has_help():
    missing = [f"{name} {p.opts[0]}" for name, cmd in main.commands.items() for p in cmd.params
               if isinstance(p, click.Option) and not p.help]
    assert not missing


def _readme():
    from pathlib import Path

    return (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _parse(command: str, flags: str):
    """``command`` (two arguments, then ``flags``) parsed by click: its context and the options the flags name."""
    ctx = main.commands[command].make_context(command, ["A", "B", *flags.split()])
    named = {p.name for p in main.commands[command].params
             if isinstance(p, click.Option) and ctx.get_parameter_source(p.name) == click.core.ParameterSource.COMMANDLINE}
    return ctx, named


def test_the_readme_names_the_default_recipe():
    from dataclasses import fields

    from pix2grasp.generators.pix2pix.config import PAPER_SCALE, RECIPE_FIELDS

    flags = re.search(r"`train`'s defaults are this recipe:\s*`([^`]+)`", _readme()).group(1)
    ctx, named = _parse("train", flags)
    assert named >= set(RECIPE_FIELDS) | set(PAPER_SCALE) | {"depth_channel"}
    defaults = TrainConfig()
    for name in named:
        value = ctx.params[name] if name != "patch" else int(ctx.params[name])
        assert value == getattr(defaults, name), name
    assert {f.name for f in fields(TrainConfig)} >= named


def test_the_readme_names_the_pairs_and_annotate_defaults_of_the_recipe():
    import inspect

    from pix2grasp.annotator.annotate import annotate
    from pix2grasp.generators.pix2pix.pairs import make_pairs

    found = re.search(r"`pairs`' defaults add to it: `([^`]+)`, and `annotate`'s: `([^`]+)`", _readme())
    assert found, "the README no longer names pairs' and annotate's part of the recipe"
    for command, flags, api in (("pairs", found.group(1), make_pairs), ("annotate", found.group(2), annotate)):
        ctx, named = _parse(command, flags)
        assert named, command
        signature = inspect.signature(api).parameters
        for name in named:
            option = next(p for p in main.commands[command].params if p.name == name)
            assert ctx.params[name] == option.default == signature[name].default, (command, name)


def test_train_options_are_the_configs_defaults():
    params = {p.name: p for p in main.commands["train"].params}
    for name in ("steps", "ngf", "head", "mask_channel", "edge_weight", "best_of", "lambda_l1", "val_views"):
        assert params[name].default == TrainConfig.default(name), name
        assert params[name].help == TrainConfig.help(name)


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    """scenes -> pairs -> train (2 steps; the default recipe, one run) through the command line, once."""
    d = tmp_path_factory.mktemp("cli")
    out = _ok(["scenes", d / "scenes", "--count", 4, "--seed", 2, "--camera", "anukul", "--check"])
    assert "4 images" in out and "segment crosses object" in out
    out = _ok(["pairs", d / "scenes", d / "pairs", "--size", 64, "--crop-size", 200, "--split", "object",
               "--val-fraction", 0.25])
    assert "pairs: train" in out
    out = _ok(["train", d / "pairs", d / "run", "--steps", 2, "--save-every", 2, "--ngf", 4, "--ndf", 4,
               "--patch", 16, "--batch-size", 2, "--val-views", 1])
    assert out.count("trained to step 2") == 1 and f"-> {d / 'run'}" in out
    return d


def test_scenes_pairs_and_train_commands(pipeline):
    # The default recipe is one run into RUN itself, as `make model` trains the bundled model.
    c = json.loads((pipeline / "run" / "config.json").read_text())
    assert (c["seed"], c["members"], c["head"], c["lambda_l1"], c["steps"], c["zoom"]) == (0, 1, "region", 1000.0, 2, 0.25)
    assert (pipeline / "run" / "best.pt").is_file() and not list((pipeline / "run").glob("member_*"))
    assert pq.read_table(pipeline / "pairs" / "pairs.parquet").num_rows > 0


def test_paper_and_a_contradicting_flag_is_an_error(pipeline, tmp_path):
    r = CliRunner().invoke(main, ["train", str(pipeline / "pairs"), str(tmp_path / "r"), "--paper", "--head", "layer"])
    assert r.exit_code != 0 and "--paper sets --head" in r.output
    out = _ok(["train", pipeline / "pairs", tmp_path / "p", "--paper", "--head", "image", "--steps", 1,
               "--save-every", 1, "--ngf", 4, "--ndf", 4, "--patch", 1, "--val-views", 1])
    assert "trained to step 1" in out
    c = json.loads((tmp_path / "p" / "config.json").read_text())  # one run, in RUN itself
    assert (c["lambda_l1"], c["zoom"], c["top_span"]) == (100.0, 0.0, False)  # no zoom, the whole mask: the paper's


def test_annotate_calibrate_and_check_commands(pipeline, tmp_path):
    out = _ok(["annotate", pipeline / "scenes", tmp_path / "ann", "--checkpoint", pipeline / "run", "--views", 1,
               "--fallback", "geometric", "--route", "translate", "--refine", "measured", "--max-concavity", 6])
    assert "4 images: 4 labelled" in out
    out = _ok(["calibrate", "--simulate", "--count", 12, "--out", tmp_path / "calib.json"])
    assert "R_T_C from 12 pairs" in out and "against the true camera pose" in out
    out = _ok(["check", tmp_path / "ann" / "annotations.parquet", tmp_path / "check", "--calibration",
               tmp_path / "calib.json"])
    checked = re.search(r"(\d+) labels on 4 images", out)  # a tiny model's labels: at least the fallback's, 1 an image
    assert checked and int(checked.group(1)) >= 4 and (tmp_path / "check" / "report.html").is_file()


def test_an_ensemble_without_validation_pairs_says_best_is_the_final_weights(pipeline, tmp_path):
    _ok(["pairs", pipeline / "scenes", tmp_path / "pairs", "--size", 64, "--crop-size", 200, "--split", "object",
         "--val-fraction", 0])
    out = _ok(["train", tmp_path / "pairs", tmp_path / "run", "--steps", 4, "--save-every", 2, "--ngf", 4, "--ndf", 4,
               "--patch", 16, "--batch-size", 2, "--members", 2])
    assert out.count("no validation pairs: best.pt is the final weights, step 4") == 2
    assert f"`pix2grasp annotate IMAGES OUT -m {tmp_path / 'run'}` lets its 2 members vote" in out
    assert "validation at this step: none" in _ok(["info", tmp_path / "run" / "member_1" / "best.pt"])
    # The run folder of an ensemble: each member in turn, seeds 0 and 1.
    out = _ok(["info", tmp_path / "run"])
    assert out.count("sha256 ") == 2 and all(f"seed {k}\n" in out for k in range(2))


def test_info_says_what_a_checkpoint_is(pipeline):
    import hashlib

    best = pipeline / "run" / "best.pt"
    out = _ok(["info", best])
    assert "step 2" in out and "head region" in out and hashlib.sha256(best.read_bytes()).hexdigest() in out
    s = json.loads(_ok(["info", best, "--json"]).splitlines()[0])
    assert s["config"]["lambda_l1"] == 1000.0 and s["parameters"] > 0 and s["config"]["seed"] == 0
    # train's default since 2026-12-25: the span limit judged on the object's top where depth shows one.
    assert f"widest openings {s['config']['opening_p95']:.1f} px (the span limit, judged on the top where depth" in out
    assert f"trained on: {s['platform']} (the seed repeats these weights on this platform only)" in out
    r = CliRunner().invoke(main, ["info", str(pipeline / "pairs" / "pairs.parquet")])
    assert r.exit_code == 1 and "not a readable checkpoint" in r.output
