"""The documents point at things that exist.

- Every citation of a section of the model document in the repository's .py, .md and .ipynb files (either spelling
  of its name, a single section, a list or a range) names a numbered heading of ``docs/model.md``.
- ``docs/model.md`` and ``docs/node_spacing.md`` name only files, modules, functions and verification cases that
  exist: backticked repository paths, backticked dotted ``debrisflow.``/``hazard.`` names (imported and looked up),
  and "case `name`" (a key of ``debrisflow.verification.CASES`` or ``KNOWN_FAILURES``); and ``docs/model.md`` places
  every verification case somewhere.
"""

from __future__ import annotations

import importlib
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "docs" / "model.md"
DOCS = (MODEL, ROOT / "docs" / "node_spacing.md")
SUFFIXES = {".py", ".md", ".ipynb"}
SKIP_DIRS = {"__pycache__", "build", "dist", "node_modules"}

# The document's name (the old reference name or the project's own, optionally closed by a backtick), then one or
# more items: "§N" or "§N.M", a range "§3–§6" / "§4-6", items joined by commas or "and". A section number ends
# at its last digit, so a full stop after it ("§4.") is punctuation.
_NUMBER = r"\d+(?:\.\d+)*"
_ITEM = rf"§\s?{_NUMBER}(?:\s*[–-]\s*§?\s?{_NUMBER})?"
CITATION = re.compile(rf"\b(?:MODEL|model)\.md`?\s*({_ITEM}(?:\s*(?:,|\band\b)\s*{_ITEM})*)")
HEADING = re.compile(rf"^#{{1,6}}\s+({_NUMBER})\.?\s", re.MULTILINE)
PATH = re.compile(r"`((?:debrisflow|hazard|tests|notebooks|data|docs)/[\w./-]+)`")
FILE_SUFFIX = r"(?<!\.(?:nc|py|md))(?<!\.(?:tif|png|csv|txt))(?<!\.(?:json|gpkg|toml))"
DOTTED = re.compile(rf"`((?:debrisflow|hazard)(?:\.[A-Za-z_]\w*)+){FILE_SUFFIX}`")  # not file names: hazard.nc
CASE = re.compile(r"\bcase `(\w+)`")
LINK = re.compile(r"\]\(([\w./-]+\.md)(?:#[\w-]*)?\)")


def cited_sections(text: str) -> list[str]:
    """The section numbers cited in ``text``, ranges of whole sections expanded (``§3–§6`` gives 3, 4, 5, 6)."""
    out: list[str] = []
    for match in CITATION.finditer(text):
        for item in re.findall(_ITEM, match.group(1)):
            ends = re.findall(_NUMBER, item)
            if len(ends) == 2 and "." not in ends[0] + ends[1] and int(ends[0]) <= int(ends[1]):
                out += [str(k) for k in range(int(ends[0]), int(ends[1]) + 1)]
            else:
                out += ends
    return out


def headings(text: str) -> set[str]:
    """The numbers of the numbered headings (``## 3. ...``, ``### 3.2 ...``) of a markdown text."""
    return set(HEADING.findall(text))


def repository_files():
    """The .py, .md and .ipynb files of the repository, hidden folders (.git, .venv) and build output left out.
    This file is left out too: its examples cite sections that do not exist on purpose."""
    me = Path(__file__).resolve()
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if not d.startswith(".") and d not in SKIP_DIRS and not d.endswith(".egg-info")]
        for name in files:
            path = Path(folder) / name
            if path.suffix in SUFFIXES and path.resolve() != me:
                yield path


def missing_citations(files, sections: set[str]) -> tuple[int, list[str]]:
    """How many citations ``files`` hold, and ``path:line: §N`` for each that names none of ``sections``."""
    count, missing = 0, []
    for path in map(Path, files):
        text = path.read_text(encoding="utf-8")
        for match in CITATION.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            for section in cited_sections(match.group(0)):
                count += 1
                if section not in sections:
                    label = path.relative_to(ROOT) if ROOT in path.resolve().parents else path
                    missing.append(f"{label}:{line}: §{section}")
    return count, missing


def resolve(dotted: str):
    """Import the longest importable module prefix of ``dotted`` and look the rest up as attributes."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for name in parts[k:]:
            obj = getattr(obj, name)
        return obj
    raise ImportError(dotted)


# ------------------------------------------------------------------------------------------------ the parser
NAME = "MODEL" + ".md"  # spelt apart so that the scan of the repository never reads these examples as citations


@pytest.mark.parametrize("text, expected", [
    (f"docstring (MODEL{'.md'} §1, §4, §5, §6).", ["1", "4", "5", "6"]),
    (f"the drag law of `{NAME}` §4; thesis eq. 2.23", ["4"]),
    (f"(`{NAME}` §3–§6,\n§10), run with", ["3", "4", "5", "6", "10"]),
    (f"as in {NAME} §4. Next sentence §7", ["4"]),
    (f"(`{NAME}` §5, §6; seed §4.7)", ["5", "6"]),
    ("see docs/model.md §8.4 and §9", ["8.4", "9"]),
    (f"{NAME} §4-6", ["4", "5", "6"]),
    (f"the one written out in `{NAME}` of the project documents", []),
])
def test_citations_are_read_in_every_form_the_repository_uses(text, expected):
    assert cited_sections(text) == expected


def test_headings_are_read_with_and_without_a_full_stop():
    text = "# Title\n\n## 3. Balance\n\n### 3.2 Two-phase\n\nnot ## 4. a heading\n#### 12 References\n"
    assert headings(text) == {"3", "3.2", "12"}


def test_a_citation_of_a_missing_section_is_reported(tmp_path):
    doc = tmp_path / "note.md"
    doc.write_text(f"fine ({NAME} §2),\nfine (docs/model.md §3.1), missing ({NAME} §2, §42)\n", encoding="utf-8")
    count, missing = missing_citations([doc], {"2", "3.1"})
    assert count == 4
    assert missing == [f"{doc}:2: §42"]


# ------------------------------------------------------------------------------------------------ the repository
def test_model_document_numbers_sections_1_to_10():
    found = headings(MODEL.read_text(encoding="utf-8"))
    assert {str(k) for k in range(1, 11)} <= found


def test_every_citation_names_a_section_of_the_model_document():
    sections = headings(MODEL.read_text(encoding="utf-8"))
    count, missing = missing_citations(repository_files(), sections)
    # the code, README and notebooks cite the model document about a hundred times; finding none means the
    # pattern or the scan broke, not that all is well
    assert count > 50, f"only {count} citations found"
    assert not missing, "citations of sections docs/model.md does not have:\n" + "\n".join(missing)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_documents_name_only_files_that_exist(doc):
    text = doc.read_text(encoding="utf-8")
    paths = set(PATH.findall(text))
    links = set(LINK.findall(text))
    assert paths, f"{doc.name} names no repository file: the pattern broke"
    gone = sorted(p for p in paths if not (ROOT / p).exists())
    gone += sorted(p for p in links if not (doc.parent / p).exists())
    assert not gone, f"{doc.name} names files that do not exist: {gone}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_documents_name_only_modules_and_functions_that_exist(doc):
    names = sorted(set(DOTTED.findall(doc.read_text(encoding="utf-8"))))
    assert names, f"{doc.name} names no debrisflow/hazard object: the pattern broke"
    gone = []
    for name in names:
        try:
            resolve(name)
        except (ImportError, AttributeError) as exc:
            gone.append(f"{name} ({type(exc).__name__}: {exc})")
    assert not gone, f"{doc.name} names objects that do not exist: {gone}"


def test_model_document_names_only_real_verification_cases_and_places_every_case():
    from debrisflow.verification import CASES, KNOWN_FAILURES

    cases = set(CASES) | set(KNOWN_FAILURES)  # a known failure is a case too, run when named
    named = set(CASE.findall(MODEL.read_text(encoding="utf-8")))
    assert named - cases == set(), f"unknown cases: {sorted(named - cases)}"
    assert cases - named == set(), f"cases docs/model.md does not place: {sorted(cases - named)}"


# ------------------------------------------------------------------------------------------------ the user guide
#: The user documents: the front page and every page of the user guide (the changelog is history, by design).
USER_DOCS = (ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted(p for p in (ROOT / "docs").glob("*.md")))
#: Pages the user guide links to that another change writes (docs/verification.md, generated from
#: ``debrisflow verify``); a link to one is allowed while it is absent.
PENDING_PAGES = {"verification.md"}
HISTORY = re.compile(r"this stop|last stop|the stop before|\bissue [0-9]+\b|\b(?:at|on|against) (?:commit )?[0-9a-f]{7}\b"
                     r"|\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,12}\b", re.IGNORECASE)


def test_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert 100 < len(lines) < 400, f"README.md has {len(lines)} lines"


@pytest.mark.parametrize("doc", USER_DOCS, ids=lambda p: p.name)
def test_user_documents_hold_no_development_history(doc):
    text = doc.read_text(encoding="utf-8")
    # generated figure blocks are checked by tests/hazard/test_docfigures.py (their provenance names no commit)
    text = re.sub(r"<!-- figure:([\w-]+):start.*?<!-- figure:\1:end -->", "", text, flags=re.DOTALL)
    hits = [f"{doc.name}:{k}: {line.strip()[:80]}" for k, line in enumerate(text.splitlines(), 1)
            if HISTORY.search(line)]
    assert not hits, "development history belongs in devnotes/measurements.md:\n" + "\n".join(hits)


@pytest.mark.parametrize("doc", USER_DOCS, ids=lambda p: p.name)
def test_user_documents_name_files_modules_and_pages_that_exist(doc):
    text = doc.read_text(encoding="utf-8")
    gone = sorted(p for p in set(PATH.findall(text)) if not (ROOT / p).exists())
    gone += sorted(p for p in set(LINK.findall(text))
                   if not (doc.parent / p).exists() and Path(p).name not in PENDING_PAGES)
    for name in sorted(set(DOTTED.findall(text))):
        try:
            resolve(name)
        except (ImportError, AttributeError) as exc:
            gone.append(f"{name} ({type(exc).__name__})")
    assert not gone, f"{doc.name} names what does not exist: {gone}"


def test_the_history_pattern_catches_what_it_is_meant_to():
    for text in ("measured at this stop", "as in issue 9", "the last stop's", "measured at fab64ef", "on commit 18ecea4"):
        assert HISTORY.search(text), text
    for text in ("the flow stops on the screens", "a tissue of 9 m", "stop_at_rest", "sha256 9f4e03e3619c98a6"):
        assert not HISTORY.search(text), text


def test_model_document_has_the_current_law_table():
    """docs/model.md §4.1 carries the table ``debrisflow.rheology.law_table`` prints from the laws' declarations."""
    from debrisflow.rheology import DOCS_END, DOCS_START, law_table

    text = MODEL.read_text(encoding="utf-8")
    block = text.split(DOCS_START)[1].split(DOCS_END)[0]
    assert block.strip() == law_table(), "the law table is stale: python -m debrisflow.cli laws --docs"
