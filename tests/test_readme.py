"""Every example in README.md runs as written.

Each ```python block is executed in a fresh namespace, in the README's order (the suite runs
under x64; the examples are written for any float dtype). Each ```toml block is a sweep
configuration that must validate against its schema.
"""

import re
import tomllib
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", README.read_text(), flags=re.M | re.S)
PYTHON = [code for lang, code in BLOCKS if lang == "python"]
TOML = [code for lang, code in BLOCKS if lang == "toml"]


def test_the_readme_has_examples():
    assert len(PYTHON) >= 5 and TOML


@pytest.mark.parametrize("k", range(len(PYTHON)))
def test_python_example_runs(k, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    exec(compile(PYTHON[k], f"README.md python block {k}", "exec"), {"__name__": "__readme__"})


@pytest.mark.parametrize("k", range(len(TOML)))
def test_toml_example_is_a_valid_sweep_config(k):
    import ojax
    from ojax.crawl.sweep import crawl_sweep_schema

    raw = tomllib.loads(TOML[k])
    schema = ojax.ARM_SWEEP_SCHEMA if "grid" in raw else crawl_sweep_schema()
    ojax.validate_config(raw, schema)
