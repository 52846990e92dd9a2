"""docs/tutorial.ipynb runs headless, top to bottom, on a fresh kernel of this Python (nbclient,
ipykernel), and its cells print what they say."""

import nbformat
from nbclient import NotebookClient

from conftest import ROOT, need_experts


def test_the_tutorial_notebook_runs_headless():
    need_experts()
    nb = nbformat.read(ROOT / "docs" / "tutorial.ipynb", as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(ROOT / "docs")}}).execute()
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert errors == []
    assert "same as Gymnasium's: True" in text
    assert "terminated=True" in text
    ret = float(text.split("expert return ")[1].split()[0])
    assert ret > 3000, ret
    assert "BC policy after 1000 steps of training: return" in text
