"""Every Python block of the manual (README.md and docs/*.md) runs as shown, each in a fresh
interpreter in a scratch folder, with the expert files found as a user's are (MJIL_EXPERTS)."""

import os
import re
import subprocess
import sys

import pytest

from conftest import ROOT, need_experts

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def blocks():
    found = []
    for page in PAGES:
        for i, m in enumerate(BLOCK.finditer(page.read_text(encoding="utf-8"))):
            found.append(pytest.param(m.group(1), id=f"{page.relative_to(ROOT)}#{i + 1}"))
    return found


def test_the_manual_has_its_python_examples():
    # The precondition of the test below: the README's example and the Python page's.
    ids = [p.id for p in blocks()]
    assert "README.md#1" in ids and "docs/python.md#1" in ids, ids


@pytest.mark.parametrize("code", blocks())
def test_a_python_block_of_the_manual_runs(code, tmp_path):
    experts = need_experts()
    env = {**os.environ, "MJIL_EXPERTS": str(experts), "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-4000:]
    for line in out.stdout.splitlines():
        # What a block prints is a result, never an error text.
        assert "Error" not in line, out.stdout


def test_the_docstrings_state_each_setting_as_the_manual_does():
    """run_hw1's and sac's docstrings, `--help` and the manual's flag tables are one text."""
    import mjil
    pages = [("hw1", mjil.run_hw1, "docs/homework.md", "run_hw1"), ("sac", mjil.sac, "docs/sac.md", "mjil sac")]
    for algorithm, fn, page, command in pages:
        text = (ROOT / page).read_text(encoding="utf-8")
        table = text.split(f"<!-- gen:flags:{command} -->")[1].split("<!-- /gen:")[0]
        rows = [r for r in table.splitlines() if r.startswith("| `--")]
        assert len(rows) == len(mjil._mjil.settings_help(algorithm)) > 10, (page, len(rows))
        for row in rows:
            flags, default, what = (c.strip() for c in row.strip("| ").split(" | "))
            name = flags.split(",")[0].strip("`").removeprefix("--")
            line = f"    {name} (default: {default}): {what.replace(chr(92) + '|', '|')}"
            assert line in fn.__doc__, line


def test_the_typed_stubs_give_every_public_name_and_every_setting_by_keyword():
    """mjil/_api.pyi (what a type checker and an IDE read in place of _api.py) has every
    public function and class of _api.py, and each training function takes each of its
    algorithm's settings by keyword, typed."""
    import ast
    import inspect

    import mjil
    from mjil import _api

    stub = ast.parse(open(os.path.splitext(_api.__file__)[0] + ".pyi", encoding="utf-8").read())
    stubbed = {n.name: n for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    public = {n for n, v in vars(_api).items() if not n.startswith("_") and getattr(v, "__module__", "") == _api.__name__}
    assert public and public <= set(stubbed), sorted(public - set(stubbed))
    for algorithm, name in [("hw1", "run_hw1"), ("sac", "sac"), ("iqlearn", "iqlearn"), ("sqil", "sqil"), ("dac", "dac")]:
        fn = stubbed[name]
        keywords = [a.arg for a in fn.args.kwonlyargs]
        assert keywords == ["on_iteration"] + [s[0] for s in mjil._mjil.settings_help(algorithm)], name
        assert all(a.annotation is not None for a in fn.args.kwonlyargs), name
        assert list(inspect.signature(getattr(mjil, name)).parameters)[:2] == ["args", "on_iteration"]
