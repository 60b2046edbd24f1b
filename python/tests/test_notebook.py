"""examples/moduli.ipynb runs from top to bottom (nbclient, the venv's own kernel) and shows its
figure of K and mu against p."""

import nbclient
import nbformat

from conftest import ROOT


def test_the_example_notebook_runs_and_plots(tmp_path):
    nb = nbformat.read(ROOT / "examples" / "moduli.ipynb", as_version=4)
    nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs), "the figure is shown"
    assert (tmp_path / "moduli.png").stat().st_size > 1000
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert text.count("K rel") == 3, text
