"""obe's console for Snakemake (issue 21 item 3): Snakemake's own console, with its long job lines
shortened.

Snakemake prints every job's fields on one line each; on this workflow the aggregation, report
and selection jobs list dozens to hundreds of files (the report's input line is ~20,000
characters), and a job's ``reason:`` repeats them. This logger plugin is Snakemake's default
console handler (same formatter, filter, colours, quietness) with one change: a job field line
(``input:``, ``output:``, ``reason:``, ``shell:``, ...) longer than :data:`LIMIT` characters is cut
at an item boundary and ends with how much was left out; a bare list (the dry run's rules per
reason) is wrapped. Every other line is left whole, so an error's one clear line is never cut.
The untouched text goes to Snakemake's own log file (``.snakemake/log/``, written by its file
handler, which this plugin does not replace; a dry run writes none: ``OBE_CONSOLE_FULL=1``
prints the console unshortened).

Snakemake finds the plugin by its module name (``snakemake_logger_plugin_<name>``, as its
executor plugins); ``profiles/default/config.yaml`` selects it (``logger: obe``) for every run in
this folder. Standard library only: Snakemake imports every installed plugin at start-up.
"""
from __future__ import annotations

import os
import re
import sys
import textwrap

from snakemake.logging import ColorizingTextHandler
from snakemake_interface_logger_plugins.base import LogHandlerBase

#: The longest console line a job field may print (issue 21: "no line over ~300 characters").
LIMIT = 300
#: The job fields Snakemake prints one per line (snakemake.logging.DefaultFormatter); "Input
#: files updated by another job" and the like are inside ``reason:``.
FIELD = re.compile(r"^(\s*)(input|output|log|benchmark|reason|shell|params|wildcards|resources"
                   r"|conda-env|container|message|affected files|jobid|Shell command)\s*:")
#: The shell-command fields: left whole when the user asked for them (``-p``).
SHELL = re.compile(r"^\s*(shell|Shell command)\s*:")


#: A line that is a list (Snakemake's dry-run summary of rules per reason), or the start
#: banner's echo of the command line: wrapped, not cut.
LIST = re.compile(r"^(\s*)(\S+(, \S+){3,}|Command: .*)$")


def shorten(line: str, limit: int = LIMIT, keep_shell: bool = False) -> str:
    """``line`` itself when it is at most ``limit`` characters, or neither a job field nor a
    list. A job field: its first items (cut after a ``, `` or ``; `` separator, or at the limit
    when it has none) and ``... (+N items, M chars more)``, at most ``limit`` characters. A
    list (``a, b, c, ...``): wrapped into lines of at most ``limit`` at its indentation, nothing
    left out. Anything else (an error message, a command the user asked for) stays whole."""
    if len(line) <= limit or (keep_shell and SHELL.match(line)):
        return line
    field = FIELD.match(line)
    if field:
        head = line[: limit - 50]  # the note fits in the 50 left
        cut = max(head.rfind(", "), head.rfind("; "))
        if cut > len(field.group(0)):
            head = head[:cut]
        rest = line[len(head):]
        items = len(re.findall(r"[,;] ", rest))
        return f"{head} ... (+{items} items, {len(rest)} chars more)"
    listed = LIST.match(line)
    if listed:
        indent = listed.group(1)
        more = indent + ("    " if listed.group(2).startswith("Command: ") else "")
        return textwrap.fill(line.strip(), width=limit, initial_indent=indent,
                             subsequent_indent=more, break_long_words=False,
                             break_on_hyphens=False)
    return line


def shorten_text(text: str, limit: int = LIMIT, keep_shell: bool = False) -> str:
    """:func:`shorten` on every line of a (multi-line) console message; the environment
    variable ``OBE_CONSOLE_FULL=1`` turns it off (e.g. for the whole lines of a dry run, which
    writes no log file)."""
    if os.environ.get("OBE_CONSOLE_FULL") == "1":
        return text
    return "\n".join(shorten(line, limit, keep_shell) for line in text.split("\n"))


class LogHandler(LogHandlerBase, ColorizingTextHandler):
    """Snakemake's console handler whose formatted messages pass :func:`shorten_text`."""

    def __init__(self, common_settings, settings) -> None:
        ColorizingTextHandler.__init__(
            self, nocolor=common_settings.nocolor,
            stream=sys.stdout if common_settings.stdout else sys.stderr)
        self.common_settings = common_settings
        self.settings = settings

    emit = ColorizingTextHandler.emit

    def format(self, record) -> str:
        text = ColorizingTextHandler.format(self, record)  # Snakemake's formatter
        if not isinstance(text, str):
            return text
        return shorten_text(text, keep_shell=bool(self.common_settings.printshellcmds))

    @property
    def writes_to_stream(self) -> bool:  # replaces Snakemake's default console handler
        return True

    @property
    def writes_to_file(self) -> bool:
        return False

    @property
    def has_filter(self) -> bool:  # Snakemake attaches its default filter (quiet, dry run)
        return False

    @property
    def has_formatter(self) -> bool:  # ... and its default formatter
        return False

    @property
    def needs_rulegraph(self) -> bool:
        return False
