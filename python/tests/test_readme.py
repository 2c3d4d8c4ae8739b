"""The README's Python snippets run as written."""
import os
import re

import numpy as np

from conftest import source_dir


def readme_snippets():
    with open(os.path.join(source_dir(), "README.md")) as f:
        text = f.read()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_python_snippets_run(capsys):
    snippets = readme_snippets()
    assert snippets, "README.md has no ```python block"
    for code in snippets:
        scope = {}
        exec(compile(code, "README.md", "exec"), scope)
    # The quick start recovers its own truth from exact ranges.
    r = scope["r"]
    assert r.status == "ok"
    assert np.allclose(r.pose, [3.0, -2.0, 0.7], atol=1e-9)
    assert "ok" in capsys.readouterr().out
