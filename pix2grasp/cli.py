"""The ``pix2grasp`` command group; each command is a thin wrapper over a library function."""

from __future__ import annotations

import functools
import inspect
import json
import math
import sys

import click

from .annotator.routing import MAX_CONCAVITY
from .datasets.problems import InputError, Problems
from .datasets.ranking import SUPPORT_WEIGHT
from .generators.pix2pix.config import HEADS, PAPER, PAPER_SCALE, RANKS, RECIPE_FIELDS, REFINES, SCALES, TrainConfig


def _library_call(command):
    """Run a command's library call: skipped items print to stderr as they come (through the
    ``problems`` it is handed, when it takes one), and bad input ends the command with a one-line
    error naming the file and exit code 1, instead of a traceback."""
    takes_problems = "problems" in inspect.signature(command).parameters

    @functools.wraps(command)
    def run(*args, **kwargs):
        if takes_problems:
            kwargs["problems"] = Problems(echo=lambda line: click.echo(line, err=True))
        try:
            return command(*args, **kwargs)
        except (InputError, ValueError) as err:
            raise click.ClickException(str(err)) from None

    return run


def _shard(value: str) -> tuple[int, int]:
    try:
        i, n = (int(v) for v in value.split("/"))
    except ValueError:
        raise click.BadParameter(f"expected I/N, e.g. 0/4, got {value!r}") from None
    return i, n


def _floats(value: str, name: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter(f"expected numbers separated by commas, e.g. 0.8,1, got {value!r}",
                                 param_hint=name) from None


@click.group()
@click.version_option(package_name="pix2grasp")
def main():
    """Build robot-grasp datasets: scenes, Pix2Pix, annotation, feasibility on Baxter."""


@main.command()
@click.argument("src", type=click.Path())
@click.argument("dst", type=click.Path())
@click.option("--to", "to", type=click.Choice(["cornell", "jacquard", "parquet", "label-studio"]), default=None,
              help="Output format (default: from DST's suffix; a folder means Cornell). 'label-studio' writes a "
                   "review project: tasks.json with the labels as predictions, and config.xml.")
@click.option("--depth", "depth_dir", type=click.Path(), default=None,
              help="Folder of depth images, for images without depth beside them.")
@click.option("--image-root", default=None,
              help="With --to label-studio: URL the images are served under (default: Label Studio's local files).")
@_library_call
def convert(src, dst, to, depth_dir, image_root, problems):
    """Convert SRC (Cornell folder, Jacquard folder, .parquet, a folder of parts, or a Label Studio
    export .json) to DST.

    A folder DST is a complete tree that GG-CNN's and GR-ConvNet's loaders read:
    images (hard-linked), labels, float32 depth in metres, and labels.parquet.
    """
    from .datasets.convert import convert as convert_

    s = convert_(src, dst, to=to, depth_dir=depth_dir, image_root=image_root, problems=problems)
    if s["from"] == "label-studio":
        click.echo(f"read {s['tasks']} tasks, {s['reviewed']} reviewed: "
                   + ", ".join(f"{k} {v}" for k, v in s["reviews"].items())
                   + f"; acceptance {s['acceptance']:.1%}")
        click.echo(f"wrote Cornell tree -> {s['written']}; table -> {s['table']}")
    elif s["to"] == "label-studio":
        click.echo(f"{s['tasks']} tasks with {s['predictions']} predicted rectangles -> {s['tasks_json']}")
        click.echo(f"labelling config -> {s['config']}; how to serve the images -> {s['serving']}")
    else:
        click.echo(f"read {s['images']} images ({s['from']}): {s['positives']} positive, "
                   f"{s['negatives']} negative rectangles")
        if s["dropped_negatives"]:
            click.echo(f"Jacquard holds positives only: {s['dropped_negatives']} negatives not written")
        depth = f" ({s['with_depth']} images with depth)" if "with_depth" in s else ""
        click.echo(f"wrote {s['to']} -> {s['written']}{depth}")
    click.echo(s["skipped"])


@main.command()
@click.argument("parts", type=click.Path())
@click.argument("dst", type=click.Path())
@_library_call
def merge(parts, dst):
    """Join the table PARTS (a folder of part-*.parquet, one per shard) into the file DST."""
    from .datasets.tables import REQUIRED, merge_tables

    s = merge_tables(parts, dst, require=REQUIRED)
    click.echo(f"merged {s['parts']} parts: {s['rows']} rows, {s['images']} images -> {s['written']}")


@main.command()
@click.argument("pred", type=click.Path())
@click.argument("gt", type=click.Path())
@click.option("--top-k", default=1, show_default=True, help="An image is correct if one of its top k is.")
@click.option("--iou", "iou_threshold", default=0.25, show_default=True, help="IoU must be strictly greater.")
@click.option("--angle", "angle_threshold", default=30.0, show_default=True, help="Angle difference limit, degrees.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of a table.")
@click.option("--out", type=click.Path(), default=None, help="Write per-image results to this .parquet.")
@click.option("--sheet", type=click.Path(), default=None,
              help="Write a contact sheet of the scored images to this PNG, wrong ones first: ground truth green, "
                   "labels blue if right, red if wrong.")
@click.option("--sheet-limit", default=48, show_default=True, help="At most this many images on the sheet.")
@_library_call
def evaluate(pred, gt, top_k, iou_threshold, angle_threshold, as_json, out, sheet, sheet_limit, problems):
    """Score predictions PRED against ground truth GT with the rectangle metric."""
    from .datasets.convert import evaluate as evaluate_
    from .datasets.convert import evaluation_sheet, read_rectangle_table
    from .datasets.images import write_rgb
    from .datasets.tables import write_table

    # Read once: the sheet draws the same tables the metric scores.
    pred, gt = read_rectangle_table(pred, problems, require_images=False), read_rectangle_table(gt, problems)
    result, breakdown = evaluate_(pred, gt, top_k=top_k, iou_threshold=iou_threshold,
                                  angle_threshold=angle_threshold, problems=problems)
    review = breakdown.pop("review", None)
    summary = {**result.summary(), "top_k": top_k, "iou_threshold": iou_threshold,
               "angle_threshold": angle_threshold, "breakdown": breakdown, "skipped": problems.summary()}
    if review is not None:
        summary["review"] = review
    if out:
        write_table(out, result.to_table(), kind="evaluation")
    if as_json:
        click.echo(json.dumps(summary))
    else:
        click.echo(f"rectangle metric: IoU > {iou_threshold}, angle < {angle_threshold} deg, top-{top_k}")
        click.echo(f"{'':24s}{'images':>8s}{'correct':>9s}{'accuracy':>10s}")
        click.echo(f"{'all':24s}{result.images:8d}{result.n_correct:9d}{result.accuracy:10.1%}")
        for col, cats in breakdown.items():
            for cat, r in cats.items():
                click.echo(f"{(col + '=' + cat)[:24]:24s}{r['images']:8d}{r['correct']:9d}{r['accuracy']:10.1%}")
        if result.missing:
            click.echo(f"{result.missing} image(s) had no prediction and count as wrong")
        if result.unmatched_predictions:
            click.echo(f"{result.unmatched_predictions} prediction(s) for images not in the ground truth ignored")
        if review is not None:
            shift, turn = review["edited_centre_shift_px"], review["edited_angle_change_deg"]
            click.echo("review: " + ", ".join(f"{k} {v}" for k, v in review["reviews"].items())
                       + f"; acceptance {review['acceptance']:.1%}")
            click.echo(f"edits ({shift['n']}): centre shift median {shift['median']:.1f} px (max {shift['max']:.1f}), "
                       f"angle change median {turn['median']:.1f} deg (max {turn['max']:.1f})")
        click.echo(problems.summary())
    if out:
        click.echo(f"wrote per-image results -> {out}", err=as_json)
    if sheet:
        write_rgb(sheet, evaluation_sheet(pred, gt, result, top_k=top_k, limit=sheet_limit, problems=problems))
        shown = min(sheet_limit, result.images)
        click.echo(f"wrote a sheet of {shown} images ({min(shown, result.images - result.n_correct)} wrong) -> {sheet}",
                   err=as_json)


@main.command()
@click.argument("out", type=click.Path())
@click.option("--count", default=200, show_default=True, help="Number of images.")
@click.option("--seed", default=0, show_default=True, help="Same seed, same files.")
@click.option("--camera", type=click.Choice(["cornell", "anukul"]), default="cornell", show_default=True,
              help="'cornell': near top-down, as the Cornell rig; 'anukul': the paper's D435 at 45 deg over the table.")
@click.option("--categories", default="regular,irregular,hollow", show_default=True,
              help="Comma-separated object categories, drawn uniformly.")
@click.option("--workers", default=1, show_default=True, help="Parallel processes.")
@click.option("--preview", is_flag=True, help="Write preview.png, a contact sheet of 16 labelled samples.")
@click.option("--check", is_flag=True, help="Measure the validity of the positives and print it.")
@click.option("--stroke", default=0.10, show_default=True, help="Gripper's largest opening, m.")
@click.option("--jaw", default=0.02, show_default=True, help="Gripper plate (finger) width, m.")
@click.option("--shard", default="0/1", show_default=True,
              help="I/N: render this machine's share of the COUNT images (same images whatever N).")
@click.option("--look", type=click.Choice(["plain", "photo"]), default="plain", show_default=True,
              help="'photo': warm white table, floor past its edge, dark and printed objects, blur, noise, JPEG, "
                   "as real Cornell photos look (for pre-training before real photos).")
@_library_call
def scenes(out, count, seed, camera, categories, workers, preview, check, stroke, jaw, shard, look):
    """Render COUNT synthetic Cornell-style scenes with ground-truth grasps into OUT."""
    from .datasets.gripper import Gripper
    from .generators.scenes.render import generate_scenes

    s = generate_scenes(out, count, seed=seed, camera=camera, categories=categories, workers=workers, preview=preview,
                        gripper=Gripper(max_opening=stroke, jaw_size=jaw), shard=_shard(shard), look=look)
    mix = ", ".join(f"{k} {v}" for k, v in sorted(s["categories"].items()))
    click.echo(f"{s['images']} images ({mix}); {s['positives']} positive, {s['negatives']} negative rectangles")
    rate = f", {s['images_per_second']:.1f} images/s" if s["images_per_second"] else ""
    click.echo(f"rendered {s['rendered']}, already there {s['skipped']}, re-draws {s['redraws']}{rate}")
    click.echo(f"wrote Cornell tree, masks and depth -> {out}")
    for k in ("labels", "objects", "camera", "preview"):
        if k in s:
            click.echo(f"wrote {k} -> {s[k]}")
    if check:
        from .generators.scenes.checks import validate_scenes

        v = validate_scenes(out)
        click.echo(f"positives: {v['positives']}, segment crosses object {v['crosses_object']:.1%}, "
                   f"plate midpoints on table {v['midpoints_on_table']:.1%}, both {v['valid']:.1%}")
        if v["box_positives"]:
            click.echo(f"box positives within 5 deg of a face normal: {v['box_aligned']:.1%} "
                       f"(max {v['box_max_error_deg']:.2f} deg over {v['box_positives']})")


@main.command()
@click.argument("dataset", type=click.Path())
@click.argument("out", type=click.Path())
@click.option("--size", default=256, show_default=True, help="Side of A and B, px (a power of two).")
@click.option("--crop", type=click.Choice(["object", "center", "labels"]), default="object", show_default=True,
              help="Crop policy; 'labels' leaks the answer and is for training only.")
@click.option("--crop-size", default=300, show_default=True, help="Crop window in source pixels.")
@click.option("--thickness", default=2, show_default=True, help="Rectangle line width, px.")
@click.option("--targets", type=click.Choice(["all", "one"]), default="all", show_default=True,
              help="One pair per positive rectangle, or one per image.")
@click.option("--split", type=click.Choice(["image", "object"]), default="image", show_default=True,
              help="Split images at random, or by object id so that no object is in two splits.")
@click.option("--val-fraction", default=0.1, show_default=True, help="Share of images (or objects) for val/.")
@click.option("--test-fraction", default=0.0, show_default=True, help="Share of images (or objects) for test/.")
@click.option("--seed", default=0, show_default=True, help="Seed of the split.")
@click.option("--depth-mask/--no-depth-mask", default=True, show_default=True,
              help="Complete each object mask by the image's depth where it has one (white objects on a white "
                   "table; images without depth keep the colour mask); a model trained on these pairs does the same "
                   "in annotate.")
@click.option("--workers", default=1, show_default=True, help="Parallel processes (the pairs are the same).")
@_library_call
def pairs(dataset, out, size, crop, crop_size, thickness, targets, split, val_fraction, test_fraction, seed,
          depth_mask, workers, problems):
    """Write Pix2Pix pairs (aligned A|B layout) from DATASET into OUT."""
    from .datasets.drawing import RectangleStyle
    from .generators.pix2pix.pairs import make_pairs

    s = make_pairs(dataset, out, size=size, crop=crop, crop_size=crop_size, style=RectangleStyle(thickness=thickness),
                   targets=targets, split=split, val_fraction=val_fraction, test_fraction=test_fraction, seed=seed,
                   problems=problems, depth_mask=depth_mask, workers=workers)
    click.echo(f"{s['images']} images -> pairs: " + ", ".join(f"{k} {v}" for k, v in s["pairs"].items() if v))
    click.echo(f"median rectangle in the crop: h {s['median_h']:.1f} px, w {s['median_w']:.1f} px")
    r = s["translation_right"]
    if r["labels"]:
        click.echo(f"moved to the object's top {r['top']:.1%} of {r['labels']} training labels stay right, to its "
                   f"centroid {r['centroid']:.1%}: a model of these pairs translates to the {s['translate_to']}")
    click.echo(f"wrote aligned pairs -> {out}/train, {out}/val; manifest -> {s['manifest']}")
    click.echo(s["skipped"])


def _config_option(name: str, *decls, **kw):
    """A ``train`` option whose default and help are the :class:`TrainConfig` field's."""
    flag = "--" + name.replace("_", "-")
    return click.option(*(decls or (flag,)), name, default=TrainConfig.default(name), show_default=True,
                        help=TrainConfig.help(name), **kw)


@main.command()
@click.argument("pairs_dir", metavar="PAIRS", type=click.Path())
@click.argument("run", type=click.Path())
@_config_option("steps")
@_config_option("save_every")
@_config_option("patch", type=click.Choice(["70", "16", "1"]))
@_config_option("ngf")
@_config_option("ndf")
@_config_option("batch_size")
@_config_option("lr")
@_config_option("gan_mode", type=click.Choice(["vanilla", "lsgan"]))
@_config_option("lambda_l1")
@_config_option("head", type=click.Choice(HEADS))
@_config_option("mask_channel", "--mask-channel/--no-mask-channel")
@_config_option("depth_channel", "--depth/--no-depth")
@_config_option("prior_channel", "--prior/--no-prior")
@_config_option("edge_weight")
@_config_option("moment_weight")
@_config_option("best_of")
@_config_option("rotate", "--rotate/--no-rotate")
@_config_option("tilt", type=click.FloatRange(0.0, 90.0))
@_config_option("zoom", type=click.FloatRange(0.0, None))
@_config_option("colour", type=click.FloatRange(0.0, 1.0))
@_config_option("val_views")
@_config_option("refine", type=click.Choice(REFINES))
@_config_option("rank", type=click.Choice(RANKS))
@_config_option("ema")
@_config_option("bn_batches", type=click.IntRange(0, None))
@_config_option("top_span", "--top-span/--no-top-span")
@_config_option("amp", "--amp/--no-amp")
@_config_option("seed")
@_config_option("members")
@_config_option("member_splits", "--member-splits/--no-member-splits")
@_config_option("member_objects", type=click.FloatRange(0.0, 1.0, min_open=True))
@_config_option("val_seed")
@_config_option("init", type=click.Path())
@_config_option("mix", type=click.Path())
@_config_option("mix_per_batch", type=click.IntRange(1, None))
@click.option("--paper", is_flag=True, help="The paper's exact recipe: image head, no mask, plain L1 x 100, one "
                                            "target. An explicit recipe flag that contradicts it is an error.")
@click.option("--device", default="auto", show_default=True, help="'auto' (CUDA when present), 'cpu', 'cuda', 'cuda:1'.")
@click.option("--resume", is_flag=True, help="Continue RUN/latest.pt exactly (each member's: RUN/member_K/latest.pt).")
@click.pass_context
@_library_call
def train(ctx, pairs_dir, run, paper, device, resume, **options):
    """Train Pix2Pix on PAIRS into the run folder RUN (checkpoints, metrics, best.pt).

    The defaults are TrainConfig's (pix2grasp.generators.pix2pix.config): the recipe
    that won on real photographs (benchmarks/real_photos.py), one run into RUN, as
    `make model` trains the bundled model; --members K trains K runs with seeds SEED,
    SEED + 1, ... into RUN/member_0.. that `annotate -m RUN` lets vote; --paper gives
    the paper's recipe at its scale (ngf 64, batch 1, 100K steps, unless given).
    """
    from click.core import ParameterSource

    from .annotator.scoring import grasp_scores
    from .generators.pix2pix.training import train as train_

    options["patch"] = int(options["patch"])
    if paper:
        clash = [f"--{k.replace('_', '-')}" for k in RECIPE_FIELDS
                 if ctx.get_parameter_source(k) == ParameterSource.COMMANDLINE and options[k] != PAPER[k]]
        if clash:
            raise click.UsageError(f"--paper sets {', '.join(clash)} to the paper's values; give one or the other")
        options.update(PAPER)
        options.update({k: v for k, v in PAPER_SCALE.items()
                        if ctx.get_parameter_source(k) != ParameterSource.COMMANDLINE})
    cfg = TrainConfig(**options)
    s = train_(pairs_dir, run, cfg, device=device, resume=resume, score_fn=grasp_scores)
    for m in s.get("members", [s]):
        click.echo(f"trained to step {m['step']} in {m['seconds']:.0f} s ({m['seconds_per_step'] * 1000:.0f} ms/step)"
                   + (f": {m['run']}" if "members" in s else ""))
        if m["best"] and not math.isfinite(m["best"]["key"]):
            click.echo(f"no validation pairs: best.pt is the final weights, step {m['best']['step']} -> "
                       f"{m['run']}/best.pt")
        elif m["best"]:
            click.echo(f"best checkpoint: step {m['best']['step']} -> {m['run']}/best.pt")
    click.echo(f"wrote checkpoints, metrics.parquet -> {run}" +
               (f"; `pix2grasp annotate IMAGES OUT -m {run}` lets its {cfg.members} members vote" if "members" in s
                else ""))


@main.command()
@click.argument("checkpoint", type=click.Path(), required=False)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per checkpoint instead of lines.")
@_library_call
def info(checkpoint, as_json):
    """Say what CHECKPOINT (default: the bundled model) is: digest, step, recipe, crop, medians, validation, origin.

    CHECKPOINT may be a run folder; an ensemble's (train --members) describes each member.
    """
    from .generators.pix2pix.bundle import bundled_model
    from .generators.pix2pix.training import checkpoint_info, run_checkpoints

    for path in run_checkpoints(checkpoint or bundled_model()):
        s = checkpoint_info(path)
        if as_json:
            click.echo(json.dumps(s, default=str))
            continue
        # Through TrainConfig, so fields an older checkpoint lacks read as their defaults.
        c = TrainConfig.from_dict(s["config"])
        click.echo(f"{s['path']}: step {s['step']}, {s['parameters']:,} generator parameters, {s['megabytes']:.1f} MB")
        click.echo(f"sha256 {s['sha256']}")
        click.echo(f"recipe: head {c.head}, mask channel {c.mask_channel}, depth channel {c.depth_channel}, "
                   f"prior channel {c.prior_channel}, edge weight {c.edge_weight}, moment weight {c.moment_weight}, "
                   f"best-of {c.best_of}, L1 x {c.lambda_l1}, ngf {c.ngf}, ndf {c.ndf}, patch {c.patch}, "
                   f"refine {c.refine}, rank {c.rank}, ema {c.ema}, colour {c.colour}, zoom {c.zoom}, seed {c.seed}")
        click.echo(f"input: {c.size} px from {c.crop} crops of {c.crop_size} px; medians h {c.median_h:.1f}, "
                   f"w {c.median_w:.1f} px; " + (f"widest openings {c.opening_p95:.1f} px (the span limit"
                                                   + (", judged on the top where depth shows it)" if c.top_span else ")")
                                                   if c.opening_p95 else "no span limit")
                   + ("; object masks completed by depth where found" if c.depth_mask else "")
                   + f"; translated labels to the {c.translate_to}"
                   + (f"; started from {c.init}" if c.init else "")
                   + (f"; co-trained with {c.mix_per_batch} of each batch from {c.mix}" if c.mix else "")
                   + (f"; learned from a draw of {c.member_objects:.0%} of the training objects (seed {c.seed})"
                      if c.member_objects < 1 else ""))
        m = s["metrics"]
        if m and not math.isfinite(m.get("val_l1", 0.0)):
            click.echo("validation at this step: none (trained without validation pairs)")
        elif m:
            click.echo("validation at this step: " + ", ".join(f"{k} {m[k]:.4g}" for k in
                                                               ("accuracy", "baseline_accuracy", "val_l1") if k in m))
        if s["best"]:
            click.echo(f"the run's best step: {s['best']['step']}")
        if s["ranker"]:
            from .datasets.ranking import FEATURES

            older = "" if s["ranker_features"] == len(FEATURES) else ", fitted before the image-axis ones"
            click.echo(f"ranker: fitted on {s['ranker']} training images, {s['ranker_features']} features{older}")
        else:
            click.echo("ranker: none (labels ordered by votes)")
        if s["platform"]:
            click.echo(f"trained on: {s['platform']} (the seed repeats these weights on this platform only)")
        for k, v in (s["provenance"] or {}).items():
            click.echo(f"{k}: {v}")


@main.command()
@click.argument("checkpoint", type=click.Path())
@click.argument("images", type=click.Path())
@click.argument("out", type=click.Path())
@click.option("--batch-size", default=8, show_default=True, help="Images per generator call.")
@click.option("--device", default="auto", show_default=True, help="'auto' (CUDA when present), 'cpu', 'cuda', ...")
@click.option("--stochastic", is_flag=True, help="Keep dropout on (the paper's noise).")
@click.option("--samples", default=1, show_default=True, help="Samples per image with --stochastic.")
@click.option("--views", default=1, show_default=True,
              help="Also run on up to 8 symmetries of each crop, each output mapped back.")
@click.option("--seed", default=0, show_default=True, help="Seed of the stochastic samples.")
@_library_call
def generate(checkpoint, images, out, batch_size, device, stochastic, samples, views, seed, problems):
    """Draw rectangles on every image of IMAGES with a trained CHECKPOINT."""
    from .generators.pix2pix.inference import generate_folder

    s = generate_folder(checkpoint, images, out, batch_size=batch_size, device=device, stochastic=stochastic,
                        samples=samples, seed=seed, views=views, problems=problems)
    click.echo(f"generated {s['outputs']} images for {s['images']} inputs -> {out}; manifest -> {s['manifest']}")
    click.echo(s["skipped"])


@main.command()
@click.argument("generated", type=click.Path())
@click.argument("out", type=click.Path())
@click.option("--inputs", type=click.Path(), default=None, help="The same images without rectangles.")
@click.option("--thickness", default=2.0, show_default=True, help="Line width the rectangles were drawn with.")
@click.option("--filled", is_flag=True, help="Read marks with no readable outline as filled patches (generator output).")
@_library_call
def extract(generated, out, inputs, thickness, filled, problems):
    """Read the rectangles drawn in GENERATED images into Cornell labels in OUT."""
    from .annotator.annotate import extract_folder

    s = extract_folder(generated, out, inputs=inputs, thickness=thickness, filled=filled, problems=problems)
    click.echo(f"{s['images']} images: {s['labels']} labels; " + ", ".join(f"{k} {v}" for k, v in s["statuses"].items()))
    click.echo(f"wrote labels -> {out}; poses -> {s['table']}")
    click.echo(s["skipped"])


@main.command()
@click.argument("images", type=click.Path())
@click.argument("out", type=click.Path())
@click.option("--checkpoint", "-m", type=click.Path(), multiple=True,
              help="A trained model (run/best.pt); repeat it to let several vote together (e.g. runs trained with "
                   "other --seed on the same pairs; the first one's ranker and sizes apply). Default: the bundled "
                   "model (`pix2grasp info` shows what it is).")
@click.option("--samples", default=1, show_default=True, help="K stochastic generations, clustered and ranked.")
@click.option("--views", default=8, show_default=True,
              help="Symmetries of each crop the generator also runs on (1-8); all outputs vote.")
@click.option("--scales", default=",".join(f"{v:g}" for v in SCALES), show_default=True,
              help="Crop sides the generator runs on, as shares of the training crop's, comma-separated; all "
                   "outputs vote ('1': the training crop alone).")
@click.option("--route", "route_mode", type=click.Choice(["auto", "translate", "keep"]), default="auto",
              show_default=True, help="'auto': move the label to the centroid of regular, solid objects that the "
                                      "jaws span (the paper's translation module); 'translate': always; 'keep': never.")
@click.option("--span-limit/--no-span-limit", default=True, show_default=True,
              help="With --route auto, an object wider than the model's widest training openings (95th percentile) "
                   "keeps the generator's position: the jaws could not close across it at its centroid.")
@click.option("--seat/--no-seat", default=True, show_default=True,
              help="A label drawn with its centre off the object (in a hole, past an edge) moves along its opening "
                   "onto the nearest stretch of the object; the table's seat_shift column says how far (px).")
@click.option("--translate-to", type=click.Choice(["top", "centroid"]), default=None,
              help="Where a translated label moves: where depth is beside the image (or in --depth), the centroid of "
                   "the object's top (what stands at least 3/4 of its height; without depth, the centroid), or the "
                   "object's centroid (the paper's). Default: the model's own, the one that kept more of its training "
                   "labels right (`pix2grasp info`): the top for a camera looking down whose labels close on it "
                   "(Cornell, the bundled model), the centroid for one at 45 deg (scenes --camera anukul).")
@click.option("--top-span/--no-top-span", default=None,
              help="With --translate-to top, the span limit judges the width of the object's top, where the label "
                   "lands, not of its whole mask: a box lying on its side moves to its top however wide its side. "
                   "Default: the model's own (`pix2grasp info`, train --top-span): on for train's defaults and the "
                   "bundled model.")
@click.option("--max-concavity", type=click.FloatRange(0.0, None), default=MAX_CONCAVITY, show_default=True,
              help="Px: with --route auto, an object below the solidity limit whose outline dents no deeper than this "
                   "counts as solid (a thin object's ragged edge dents it 2-4 px; a U or a handle, tens). 0: solidity "
                   "alone (the paper's rule).")
@click.option("--refine", "refine_mode", type=click.Choice(REFINES), default=None,
              help="'fixed': plate size and opening from the training medians; 'measured': opening from the object "
                   "mask across the grasp; 'none': the sizes as generated (best on real photos). Default: the "
                   "model's own (train --refine; the bundled model's: none).")
@click.option("--rank", type=click.Choice(RANKS), default=None,
              help="'learned': each image's labels ordered by the ranker the model was trained with (the likeliest "
                   "right first); 'votes': the best-supported first. Default: the model's own (train --rank).")
@click.option("--support-weight", default=SUPPORT_WEIGHT, show_default=True, type=click.FloatRange(0.0, None),
              help="With --rank learned, how much a label's votes count beside the ranker: its log-odds plus this "
                   "times the log of the votes (0: the ranker alone).")
@click.option("--fallback", type=click.Choice(["auto", "none", "geometric", "ranked"]), default="auto",
              show_default=True,
              help="'geometric': an image with no usable generated rectangle gets the geometric baseline (centroid, "
                   "minor axis); 'ranked': the baseline's rectangle also competes with the generated ones in the "
                   "ranker's order (needs --rank learned); 'none': Pix2Pix's labels only; 'auto': 'ranked' when "
                   "the labels are ordered by the model's ranker (the default models), else 'none'.")
@click.option("--overlays", is_flag=True, help="Overlay PNGs and an HTML contact sheet.")
@click.option("--shard", default="0/1", show_default=True, help="I/N: this machine's share of the images.")
@click.option("--device", default="auto", show_default=True, help="'auto' (CUDA when present), 'cpu', 'cuda', ...")
@click.option("--batch-size", default=8, show_default=True, help="Images per generator call.")
@click.option("--depth", "depth_dir", type=click.Path(), default=None,
              help="Folder of depth images, for images without depth beside them.")
@_library_call
def annotate(images, out, checkpoint, samples, views, scales, route_mode, span_limit, seat, translate_to, top_span,
             max_concavity, refine_mode, rank, support_weight, fallback, overlays, shard, device, batch_size, depth_dir,
             problems):
    """Label every image of IMAGES into OUT, with the bundled model or trained --checkpoint(s).

    OUT is a complete Cornell tree (images linked, cpos/cneg, d.tiff depth) with
    annotations.parquet; shard I of N>1 writes annotations/part-I-of-N.parquet.
    """
    from .annotator.annotate import annotate as annotate_

    s = annotate_(list(checkpoint), images, out, samples=samples, views=views, scales=_floats(scales, "--scales"),
                  route_mode=route_mode, span_limit=span_limit, seat=seat, translate_to=translate_to,
                  top_span=top_span, max_concavity=max_concavity, refine_mode=refine_mode, rank=rank,
                  support_weight=support_weight, overlays=overlays, shard=_shard(shard),
                  fallback=None if fallback == "none" else fallback, device=device, batch_size=batch_size,
                  depth_dir=depth_dir, problems=problems)
    click.echo(f"{s['images']} images: {s['labelled']} labelled, {s['rejected']} without a label; "
               f"{s['labels']} labels ({', '.join(f'{k} {v}' for k, v in s['routes'].items())})")
    click.echo("candidates: " + ", ".join(f"{k} {v}" for k, v in s["statuses"].items()))
    if s["shard_images"] != s["images"]:
        click.echo(f"this shard: {s['shard_images']} images; all shards so far: {s['images']}")
    click.echo(f"wrote Cornell tree ({s['with_depth']} of {s['labelled']} labelled images with depth) -> {out}; "
               f"table -> {s['table']}" + (f"; review -> {out}/index.html" if overlays else ""))
    click.echo(s["skipped"])


@main.command()
@click.argument("observations", type=click.Path(), required=False)
@click.option("--intrinsics", type=click.Path(), default=None, help="Intrinsics JSON (fx, fy, cx, cy, width, height).")
@click.option("--out", type=click.Path(), required=True, help="Where to write calib.json.")
@click.option("--simulate", is_flag=True, help="Make --count noisy observations of the 'anukul' set-up instead.")
@click.option("--count", default=40, show_default=True, help="Simulated observations.")
@click.option("--noise", default=0.001, show_default=True, help="RMS error of a simulated camera point, m.")
@click.option("--table-height", default=None, type=float, help="Table top z in the robot frame, m.")
@click.option("--seed", default=0, show_default=True, help="Seed of the simulated observations.")
@_library_call
def calibrate(observations, intrinsics, out, simulate, count, noise, table_height, seed):
    """Fit the camera-to-robot transform R_T_C from OBSERVATIONS.csv (or --simulate)."""
    from .calibration.camera import calibrate_camera

    s = calibrate_camera(out, observations, intrinsics=intrinsics, simulate=simulate, count=count, noise=noise,
                         table_height=table_height, seed=seed)
    if simulate:
        click.echo(f"simulated {count} observations ({noise * 1000:.1f} mm noise) -> {s['observations']}")
    click.echo(f"R_T_C from {s['n']} pairs: RMS residual {s['rms'] * 1000:.2f} mm, "
               f"max {s['max_residual'] * 1000:.2f} mm, outliers {s['outliers'] or 'none'}")
    if simulate:
        click.echo(f"against the true camera pose: {s['truth_position_error'] * 1000:.2f} mm, "
                   f"{s['truth_rotation_error_deg']:.3f} deg")
    click.echo(f"wrote calibration -> {s['written']}")


@main.command()
@click.argument("labels", type=click.Path())
@click.argument("out", type=click.Path())
@click.option("--calibration", "calibration_path", type=click.Path(), required=True, help="calib.json")
@click.option("--depth", "depth_dir", type=click.Path(), default=None, help="Folder of <image_id>d.tiff depth.")
@click.option("--replay", is_flag=True, help="Play every trajectory on the pybullet Baxter (collisions).")
@click.option("--stroke", default=0.10, show_default=True, help="Gripper's largest opening, m.")
@_library_call
def check(labels, out, calibration_path, depth_dir, replay, stroke, problems):
    """Check that the Baxter left arm can execute each label of LABELS; report into OUT."""
    from .datasets.gripper import Gripper
    from .robot_check.report import check_labels

    s = check_labels(labels, out, calibration_path, depth_dir=depth_dir, replay=replay, gripper=Gripper(max_opening=stroke),
                     problems=problems)
    click.echo(f"{s['labels']} labels on {s['images']} images: {s['feasible']} feasible ({s['feasible_share']:.1%})")
    click.echo("reasons: " + ", ".join(f"{k} {v}" for k, v in s["reasons"].items()))
    click.echo(f"{s['labels_per_second']:.0f} labels/s (IK + resolved-rate{' + replay' if replay else ''})")
    click.echo(f"wrote {s['table']}, {s['report']}, feasible labels -> {s['feasible_export']}")
    click.echo(s["skipped"])


@main.command()
@click.argument("out", type=click.Path(), default="demo-out")
@click.option("--quick", is_flag=True, help="A smaller run (about 2 minutes).")
@click.option("--checkpoint", type=click.Path(), default=None, help="Use this model instead of training one.")
@click.option("--seed", default=0, show_default=True, help="Seed of every stage; the same seed, the same files.")
@_library_call
def demo(out, quick, checkpoint, seed):
    """Run the whole pipeline on the built-in synthetic default and write OUT/index.html."""
    from .demo import DemoConfig, run_demo

    cfg = DemoConfig.quick() if quick else DemoConfig()
    cfg.seed = seed
    s = run_demo(out, cfg, checkpoint, echo=click.echo)
    st = s["stages"]
    ev = st["evaluate"]
    click.echo("")
    click.echo(f"accuracy on held-out objects: {ev['accuracy']:.1%} ({ev['correct']}/{ev['images']}) with the geometric "
               f"fallback for rejects; Pix2Pix alone {ev['pix2pix_accuracy']:.1%}; "
               f"geometric baseline {ev['baseline_accuracy']:.1%}")
    for cat, r in ev["by_category"].items():
        a = ev["pix2pix_by_category"].get(cat, {}).get("accuracy", 0.0)
        b = ev["baseline_by_category"].get(cat, {}).get("accuracy", float("nan"))
        click.echo(f"  {cat:10s} {r['accuracy']:6.1%} of {r['images']:3d} images   (Pix2Pix alone {a:.1%}, "
                   f"baseline {b:.1%})")
    click.echo(f"reject rate (generated rectangle rejected): {s['reject_rate']:.1%}")
    chk = st["check"]
    click.echo(f"feasible on the Baxter: {chk['feasible_share']:.1%} of {chk['labels']} labels "
               f"({', '.join(f'{k} {v}' for k, v in chk['reasons'].items())})")
    click.echo("time per stage: " + ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in st.items()))
    click.echo(f"wrote {out}/index.html")


if __name__ == "__main__":
    sys.exit(main())
