"""The analysis notebooks (analysis/*.ipynb): committed without outputs, and each runs top to
bottom in a fresh "python3" kernel with analysis/ as the working directory.

The kernel comes with the test extra (ipykernel); CI registers it with
``python3 -m ipykernel install --user --name python3`` (``.ci/run``).  A notebook that fails
reports the failing cell's source and traceback.
"""

import re
from pathlib import Path

import nbformat
import pytest

ANALYSIS = Path(__file__).resolve().parents[1] / "analysis"
NOTEBOOKS = sorted(ANALYSIS.glob("*.ipynb"))
EXPECTED = ("01_models_and_linearisation.ipynb", "02_low_level_ziegler_nichols.ipynb",
            "03_fuzzy_and_pso.ipynb", "04_tracking.ipynb", "05_vision_and_planning.ipynb")
CELL_TIMEOUT = 300      # s per cell; each notebook takes well under a minute in total
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def test_the_notebooks_are_there():
    assert sorted(p.name for p in NOTEBOOKS) == sorted(EXPECTED)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3"
    dirty = [i for i, cell in enumerate(nb.cells) if cell.cell_type == "code"
             and (cell.outputs or cell.execution_count is not None)]
    assert not dirty, (f"{path.name}: code cells {dirty} carry outputs or execution counts; "
                       "strip them before committing (e.g. jupyter nbconvert "
                       "--ClearOutputPreprocessor.enabled=True --inplace)")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path):
    from jupyter_client.kernelspec import NoSuchKernel
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    nb = nbformat.read(path, as_version=4)
    before = sorted(p.name for p in ANALYSIS.iterdir())
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(ANALYSIS)}})
    try:
        client.execute()
    except NoSuchKernel:
        pytest.fail("no Jupyter kernel named 'python3': run "
                    "python3 -m ipykernel install --user --name python3", pytrace=False)
    except CellExecutionError as exc:
        pytest.fail(f"{path.name} failed:\n{_ANSI.sub('', str(exc))}", pytrace=False)
    errors = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs
              if o.output_type == "error"]
    assert not errors
    assert sorted(p.name for p in ANALYSIS.iterdir()) == before, \
        f"{path.name} wrote files into analysis/"
