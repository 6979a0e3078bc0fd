"""The ``pix2grasp`` command group; each command is a thin wrapper over a library function."""

from __future__ import annotations

import json
import sys

import click

from .datasets.problems import InputError, Problems


def _fail(err: Exception) -> None:
    raise click.ClickException(str(err))


@click.group()
@click.version_option(package_name="pix2grasp")
def main():
    """Build robot-grasp datasets: scenes, Pix2Pix, annotation, feasibility on Baxter."""


@main.command()
@click.argument("src", type=click.Path())
@click.argument("dst", type=click.Path())
@click.option("--to", "to", type=click.Choice(["cornell", "jacquard", "parquet"]), default=None,
              help="Output format (default: from DST's suffix; a folder means Cornell).")
@click.option("--no-images", is_flag=True, help="Write labels only, do not copy images.")
def convert(src, dst, to, no_images):
    """Convert SRC (Cornell folder, Jacquard folder, or .parquet) to DST."""
    from .datasets.convert import convert as convert_

    problems = Problems(echo=lambda line: click.echo(line, err=True))
    try:
        s = convert_(src, dst, to=to, copy_images=not no_images, problems=problems)
    except (InputError, ValueError) as err:
        _fail(err)
    click.echo(
        f"read {s['images']} images ({s['from']}): {s['positives']} positive, {s['negatives']} negative rectangles"
    )
    if s["dropped_negatives"]:
        click.echo(f"Jacquard holds positives only: {s['dropped_negatives']} negatives not written")
    click.echo(f"wrote {s['to']} -> {s['written']}")
    click.echo(s["skipped"])


@main.command()
@click.argument("pred", type=click.Path())
@click.argument("gt", type=click.Path())
@click.option("--top-k", default=1, show_default=True, help="An image is correct if one of its top k is.")
@click.option("--iou", "iou_threshold", default=0.25, show_default=True, help="IoU must be strictly greater.")
@click.option("--angle", "angle_threshold", default=30.0, show_default=True, help="Angle difference limit, degrees.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of a table.")
@click.option("--out", type=click.Path(), default=None, help="Write per-image results to this .parquet.")
def evaluate(pred, gt, top_k, iou_threshold, angle_threshold, as_json, out):
    """Score predictions PRED against ground truth GT with the rectangle metric."""
    from .datasets.convert import evaluate as evaluate_
    from .datasets.tables import write_table

    problems = Problems(echo=lambda line: click.echo(line, err=True))
    try:
        result, breakdown = evaluate_(pred, gt, top_k, iou_threshold, angle_threshold, problems)
    except (InputError, ValueError) as err:
        _fail(err)
    summary = {**result.summary(), "top_k": top_k, "iou_threshold": iou_threshold,
               "angle_threshold": angle_threshold, "breakdown": breakdown, "skipped": problems.summary()}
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
        click.echo(problems.summary())
    if out:
        click.echo(f"wrote per-image results -> {out}", err=as_json)


@main.command()
@click.argument("out", type=click.Path())
@click.option("--count", default=200, show_default=True, help="Number of images.")
@click.option("--seed", default=0, show_default=True, help="Same seed, same files.")
@click.option("--camera", type=click.Choice(["cornell", "anukul"]), default="cornell", show_default=True)
@click.option("--categories", default="regular,irregular,hollow", show_default=True,
              help="Comma-separated object categories, drawn uniformly.")
@click.option("--workers", default=1, show_default=True, help="Parallel processes.")
@click.option("--preview", is_flag=True, help="Write preview.png, a contact sheet of 16 labelled samples.")
@click.option("--check", is_flag=True, help="Measure the validity of the positives and print it.")
@click.option("--stroke", default=0.10, show_default=True, help="Gripper's largest opening, m.")
@click.option("--jaw", default=0.02, show_default=True, help="Gripper plate (finger) width, m.")
def scenes(out, count, seed, camera, categories, workers, preview, check, stroke, jaw):
    """Render COUNT synthetic Cornell-style scenes with ground-truth grasps into OUT."""
    from .generators.grasps import Gripper
    from .generators.scenes import generate_scenes

    try:
        s = generate_scenes(out, count, seed, camera, categories, workers, preview,
                            gripper=Gripper(max_opening=stroke, jaw_size=jaw))
    except ValueError as err:
        _fail(err)
    mix = ", ".join(f"{k} {v}" for k, v in sorted(s["categories"].items()))
    click.echo(f"{s['images']} images ({mix}); {s['positives']} positive, {s['negatives']} negative rectangles")
    rate = f", {s['images_per_second']:.1f} images/s" if s["images_per_second"] else ""
    click.echo(f"rendered {s['rendered']}, already there {s['skipped']}, re-draws {s['redraws']}{rate}")
    click.echo(f"wrote Cornell tree, masks and depth -> {out}")
    for k in ("labels", "objects", "camera", "preview"):
        if k in s:
            click.echo(f"wrote {k} -> {s[k]}")
    if check:
        from .generators.scene_checks import validate_scenes

        v = validate_scenes(out)
        click.echo(f"positives: {v['positives']}, segment crosses object {v['crosses_object']:.1%}, "
                   f"plate midpoints on table {v['midpoints_on_table']:.1%}, both {v['valid']:.1%}")
        if v["box_positives"]:
            click.echo(f"box positives within 5 deg of a face normal: {v['box_aligned']:.1%} "
                       f"(max {v['box_max_error_deg']:.2f} deg over {v['box_positives']})")


@main.command()
@click.argument("out", type=click.Path(), default="demo-out")
def demo(out):
    """Run the whole pipeline on the built-in synthetic default (not built yet)."""
    click.echo("pix2grasp demo: not built yet (see the demo issue); the data layer is ready: "
               "try `pix2grasp convert` and `pix2grasp evaluate`.")


if __name__ == "__main__":
    sys.exit(main())
