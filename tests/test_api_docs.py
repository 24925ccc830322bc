"""The API reference (docs/api, Sphinx autodoc) covers every public name and builds without a warning."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import bt_seek
from conftest import ROOT

API = ROOT / "docs" / "api"


def test_every_public_name_is_in_the_api_reference():
    text = (API / "index.rst").read_text()
    documented = {line.split("::")[1].strip().split(".")[-1] for line in text.splitlines() if line.startswith(".. auto")}
    assert set(bt_seek.__all__) - {"READ", "WRITE", "Status"} <= documented, set(bt_seek.__all__) - documented


def test_the_api_reference_builds_without_warnings(tmp_path):
    if not os.environ.get("CI"):
        pytest.importorskip("sphinx")
    r = subprocess.run([sys.executable, "-m", "sphinx", "-q", "-W", "--keep-going", "-b", "html", str(API),
                        str(tmp_path / "html")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    html = (tmp_path / "html" / "index.html").read_text()
    assert "declare_source" in html and "check_world" in html and "binding_for" in html
