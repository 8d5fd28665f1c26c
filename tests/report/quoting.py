"""The stale-number check (issue 35 item 6), shared by the tests of each hand-written document.

Every number a document shows is one of two things:

- **quoted**: a result or setting that comes from a source anyone can regenerate (a generated
  table under ``figures/``, ``config/*.yaml``, a committed run spec or data file under ``data/``,
  a committed benchmark record). The test module computes it from that source, formats it as the
  document does, and the computed text must equal the quoted text and appear verbatim in the
  document: ``{"final return 1.17 vs 3.57": f"final return {odqn:.2f} vs {bdqn:.2f}"}``.
- **literal**: a number that is not a result: a reference into the paper (``eq. 12``,
  ``Sec. III``), a command's argument (``--cores 2``), an issue number, a date, a version pin, a
  line of an example. Listed verbatim with the context that makes it one, under a kind.
  One kind is weaker than a quote and says so: ``measured``, a number printed by a dated run of
  a command that the document names, whose output is not committed anywhere (a timing, a
  diagnosis trace); the test module names that command (:func:`commands_exist`), so the reader
  can rerun it, but cannot compare the number.

A number in neither fails the test, so a number added to a document without a source is named
at once; a source that moves makes its quote stale and fails the comparison. Numbers inside
identifiers (``h512``, ``block0``, ``fig3.png``) are not numbers here: the lookbehind below skips
digits glued on their left to a letter, an underscore or a dot.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

#: A number as a reader sees one: optional sign, digits with ``,`` or ``.`` groups; not glued on
#: its left to a letter, an underscore or a dot (``h512``, ``v2``, ``block_0``, ``.5`` of a
#: file name); a range's or a fraction's second number counts (``10-400``, ``7/20``).
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:[.,]\d+)*")

#: The kinds a literal may have (a kind outside this list is a typo in a test module).
LITERAL_KINDS = ("paper", "command", "issue", "date", "version", "example", "unit", "prose",
                 "measured")


def numbers(text: str) -> list[str]:
    """The numbers of ``text`` in reading order (see :data:`NUMBER`)."""
    return NUMBER.findall(text)


def _check_context(text: str, where: str) -> None:
    """A quote or literal must carry context: at least one letter beside its digits, so that a
    bare ``"2"`` cannot blank out every 2 of a document."""
    if not re.search(r"[A-Za-z]", text):
        raise ValueError(f"{where} {text!r} has no context (a letter beside the digits)")


def stale(document: str, quotes: Mapping[str, str]) -> list[str]:
    """The quotes whose source now gives another text, or that the document no longer holds,
    each as a readable line (empty: every quote is its source's)."""
    bad = []
    for quoted, value in quotes.items():
        _check_context(quoted, "quote")
        if value != quoted:
            bad.append(f"quotes {quoted!r}; its source now gives {value!r}")
        elif quoted not in document:
            bad.append(f"{quoted!r} is no longer in the document (drop it from the test)")
    return bad


def unsourced(document: str, quotes: Iterable[str],
              literals: Mapping[str, Iterable[str]]) -> list[str]:
    """The numbers of ``document`` that no quote and no literal covers. Longer texts are blanked
    first, so a literal inside a longer quote does not split it."""
    covered = list(quotes)
    for kind, texts in literals.items():
        if kind not in LITERAL_KINDS:
            raise ValueError(f"literal kind {kind!r} is not one of {LITERAL_KINDS}")
        for text in texts:
            _check_context(text, f"{kind} literal")
            if text not in document:
                raise AssertionError(f"{kind} literal {text!r} is no longer in the document")
            covered.append(text)
    rest = document
    for text in sorted(set(covered), key=len, reverse=True):
        rest = rest.replace(text, " ")
    return numbers(rest)


def commands_exist(document: str, commands: Iterable[str], root) -> list[str]:
    """For ``measured`` literals: the commands (``python benchmarks/x.py ...``) that the document
    must name and whose script must exist under ``root``; returns what is missing."""
    missing = []
    for command in commands:
        if command not in document:
            missing.append(f"the document no longer names {command!r}")
        script = next((w for w in command.split() if w.endswith(".py")), None)
        if script and not (root / script).exists():
            missing.append(f"{script} (named by {command!r}) does not exist")
    return missing
