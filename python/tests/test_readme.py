"""The README's Python example, extracted from README.md and run as written (from the
repository's root), so the README cannot drift; then the figure it saves is checked."""

import pathlib
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

from conftest import ROOT


def readme_example():
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1, "README's Python section has one python block"
    return blocks[0]


def test_the_readme_example_runs_and_plots_the_compensated_rates(at_root, tmp_path):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 10
    png = ROOT / "compensated.png"
    png.unlink(missing_ok=True)
    plt.close("all")
    scope = {}
    exec(compile(code, "README.md", "exec"), scope)
    try:
        assert png.exists()
        image = mpimg.imread(png)
        assert image.shape[0] > 300 and image.shape[1] > 400
        assert image[..., :3].std() > 0.05  # not a blank canvas
        ax = plt.gcf().axes[0]
        assert "compensated" in ax.get_title()
        assert ax.get_xlabel() == "time (s)" and "(deg/s)" in ax.get_ylabel()
        legend = ax.get_legend()
        assert [t.get_text() for t in legend.get_texts()] == ["x", "y", "z"]
        # what it plots: the compensated rates, at rest near zero
        out, cal = scope["out"], scope["cal"]
        assert len(ax.get_lines()) == 3
        assert cal.objective_kind == "poses" and cal.identifiability["identifiable"] == 12
        first_pose = slice(540, 1271)  # sections.json's x_p
        assert abs(out.gyro[first_pose].mean(axis=0)).max() < 1e-3  # rad/s
    finally:
        png.replace(tmp_path / "compensated.png")
        plt.close("all")
