"""CITATION.cff is valid CFF 1.2.0 (JSON schema), and the README's BibTeX agrees with it."""
import datetime
import hashlib
import json
import re
import tomllib
from pathlib import Path

import jsonschema
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = ROOT / "tests/data/cff-schema-1.2.0.json"
SCHEMA_SHA256 = "0b8d22140da702d766df318dcff3a91af2f39521298dcf36d76315fd99cc169b"
PAPER_TITLE = "Exploration Driven by an Optimistic Bellman Equation"
PAPER_AUTHORS = [("Samuele", "Tosatto"), ("Carlo", "D'Eramo"), ("Joni", "Pajarinen"),
                 ("Marcello", "Restelli"), ("Jan", "Peters")]


def _dates_to_str(obj):
    """The schema's own note: YAML dates must be cast to strings before validation."""
    if isinstance(obj, dict):
        return {k: _dates_to_str(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_dates_to_str(v) for v in obj]
    if isinstance(obj, (datetime.date, datetime.datetime)):
        return obj.isoformat()
    return obj


def load_cff(text=None):
    return _dates_to_str(yaml.safe_load(text if text is not None else
                                        (ROOT / "CITATION.cff").read_text()))


def errors(cff):
    schema = json.loads(SCHEMA.read_text())
    validator = jsonschema.Draft7Validator(schema, format_checker=jsonschema.Draft7Validator.FORMAT_CHECKER)
    return sorted(validator.iter_errors(cff), key=lambda e: list(e.absolute_path))


def test_vendored_schema_is_the_cff_1_2_0_schema():
    assert hashlib.sha256(SCHEMA.read_bytes()).hexdigest() == SCHEMA_SHA256
    schema = json.loads(SCHEMA.read_text())
    assert schema["$id"].startswith("https://citation-file-format.github.io/1.2.0/")
    jsonschema.Draft7Validator.check_schema(schema)


def test_citation_cff_is_valid():
    errs = errors(load_cff())
    assert not errs, "\n".join(f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in errs)


def test_citation_cff_content():
    cff = load_cff()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert cff["cff-version"] == "1.2.0"
    assert cff["title"] == ("obe-artifact: a reproduction of Exploration Driven by an "
                            "Optimistic Bellman Equation")
    assert cff["version"] == project["version"] == "0.2.0"  # the release with the 50k verdicts
    assert cff["license"] == project["license"] == "MIT"
    assert cff["date-released"] == "2026-12-16"
    assert cff["authors"] == [{"name": "obe-artifact contributors"}]
    pref = cff["preferred-citation"]
    assert pref["type"] == "conference-paper"
    assert pref["title"] == PAPER_TITLE
    assert [(a["given-names"], a["family-names"]) for a in pref["authors"]] == PAPER_AUTHORS
    assert pref["year"] == 2019
    assert "IJCNN" in pref["collection-title"] and "IJCNN" in pref["conference"]["name"]


@pytest.mark.parametrize("breakage", [
    lambda c: c.pop("message"),
    lambda c: c.update({"date-released": "12/12/2026"}),
    lambda c: c["preferred-citation"].update({"type": "paper"}),
    lambda c: c.update({"licence": "MIT"}),
    lambda c: c.update({"cff-version": "1.1.0"}),
])
def test_schema_rejects_broken_files(breakage):
    cff = load_cff()
    breakage(cff)
    assert errors(cff)


def test_bibtex_agrees_with_cff():
    text = (ROOT / "README.md").read_text()
    entries = re.findall(r"```bibtex\n(.*?)```", text, flags=re.S)
    assert len(entries) == 2
    paper, artifact = entries
    cff = load_cff()
    assert "@inproceedings{" in paper and f"title     = {{{PAPER_TITLE}}}" in paper
    authors = re.search(r"author\s*=\s*\{(.*)\},", paper).group(1).split(" and ")
    assert authors == [f"{family}, {given}" for given, family in PAPER_AUTHORS]
    assert "year      = {2019}" in paper and "IJCNN" in paper
    assert "@software{" in artifact and f"{{{cff['title']}}}" in artifact
    assert f"version = {{{cff['version']}}}" in artifact
    assert f"date    = {{{cff['date-released']}}}" in artifact
