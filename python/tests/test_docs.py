"""The Python code of docs/python.md runs as written, from the repository's root."""

import os
import re

from conftest import REPO


def test_docs_python_example_runs(capsys):
    text = (REPO / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/python.md has a python example"
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        for block in blocks:
            exec(compile(block, "docs/python.md", "exec"), {})
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "3 ['q1', 'q2', 'q3']" in out
    assert "q: expected shape (3,), got (2,)" in out
