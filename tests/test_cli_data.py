import json

from click.testing import CliRunner

from pix2grasp.cli import main


def test_convert_and_evaluate_commands(cornell_sample, tmp_path):
    runner = CliRunner()
    r = runner.invoke(main, ["convert", str(cornell_sample), str(tmp_path / "c.parquet")])
    assert r.exit_code == 0, r.output
    assert "read 60 images" in r.output and "2 NaN rectangles" in r.output
    assert "291 positive, 172 negative" in r.output
    r = runner.invoke(main, ["evaluate", str(tmp_path / "c.parquet"), str(cornell_sample), "--json",
                             "--out", str(tmp_path / "per_image.parquet")])
    assert r.exit_code == 0, r.output
    result = json.loads(r.stdout.splitlines()[0])
    assert result["accuracy"] == 1.0 and result["images"] == 60 and result["correct"] == 60
    assert (tmp_path / "per_image.parquet").is_file()


def test_bad_input_gives_one_line_error(tmp_path):
    r = CliRunner().invoke(main, ["convert", str(tmp_path / "missing"), str(tmp_path / "x.parquet")])
    assert r.exit_code != 0
    assert "missing: no such file or folder" in r.output
