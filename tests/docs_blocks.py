"""The fenced code blocks of the project's Markdown pages, and the shell commands in them.

Used by ``tests/test_docs.py``.  A block is the text between an opening fence
(three or more backticks or tildes, optionally indented, followed by a language
name) and the matching closing fence.  A block whose nearest preceding
non-blank line is ``<!-- fragment -->`` is a fragment: it is only parsed.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

#: The HTML comment that marks the next block as a fragment of a larger file.
FRAGMENT_MARK = "<!-- fragment -->"

_FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})[ \t]*(?P<lang>[^\s`]*)")

#: A whole-word placeholder in a usage line: CONFIG, DIR, N, T0, SWEEP.
_PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*$")


@dataclass(frozen=True)
class Block:
    """One fenced code block.

    Attributes
    ----------
    path
        The Markdown file, relative to the repository root.
    line
        1-based line number of the opening fence.
    lang
        The fence's language name (``""`` when it has none).
    text
        The block's content, with the fence's indentation removed.
    fragment
        Whether the block is marked ``<!-- fragment -->``.
    """

    path: str
    line: int
    lang: str
    text: str
    fragment: bool

    @property
    def where(self) -> str:
        """``path:line``, for test ids and messages."""
        return f"{self.path}:{self.line}"


@dataclass(frozen=True)
class Command:
    """One shell command of a block.

    Attributes
    ----------
    argv
        The command's words (``argv[0]`` is the program).
    line
        1-based line number in the Markdown file.
    shown
        For a ``console`` block, the output lines shown under the command.
    usage
        Whether the command is a usage line (optional parts in ``[...]``,
        alternatives with ``|``, or placeholders such as ``DIR``): it can be
        parsed, after :func:`usage_to_argv`, but not run.
    """

    argv: tuple[str, ...]
    line: int
    shown: tuple[str, ...] = ()
    usage: bool = False


def read_blocks(path: Path, root: Path) -> list[Block]:
    """Every fenced code block of ``path``, in order.

    Raises
    ------
    ValueError
        If a fence is never closed (the message names the file and line).
    """
    rel = path.relative_to(root).as_posix()
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    k = 0
    while k < len(lines):
        m = _FENCE.match(lines[k])
        if not m:
            k += 1
            continue
        indent, fence, lang = m["indent"], m["fence"], m["lang"]
        prev = next((lines[j].strip() for j in range(k - 1, -1, -1) if lines[j].strip()), "")
        body: list[str] = []
        j = k + 1
        closing = re.compile(rf"^[ \t]*{re.escape(fence[0])}{{{len(fence)},}}[ \t]*$")
        while j < len(lines) and not closing.match(lines[j]):
            body.append(lines[j][len(indent) :] if lines[j].startswith(indent) else lines[j])
            j += 1
        if j == len(lines):
            raise ValueError(f"{rel}:{k + 1}: code fence is never closed")
        blocks.append(Block(rel, k + 1, lang, "\n".join(body) + "\n", prev == FRAGMENT_MARK))
        k = j + 1
    return blocks


def _is_usage(words: list[str]) -> bool:
    return any(
        "[" in w or "]" in w or "|" in w or _PLACEHOLDER.match(Path(w).stem)
        for w in words[1:]
        if not w.startswith("-")
    )


def shell_commands(block: Block) -> list[Command]:
    """The commands of a ``bash``/``sh``/``console`` block.

    ``bash`` and ``sh`` blocks: every line is a command (``#`` starts a comment,
    a trailing ``\\`` continues the line, ``&&`` and ``;`` separate commands).
    ``console`` blocks: lines starting with ``$ `` are commands; the lines under
    one, up to the next, are its shown output.
    """
    raw = block.text.splitlines()
    logical: list[tuple[int, str, list[str]]] = []  # (line, command text, shown output)
    k = 0
    while k < len(raw):
        line_no = block.line + 1 + k
        text = raw[k]
        if block.lang == "console":
            if not text.startswith("$ "):
                if logical:
                    logical[-1][2].append(text)
                k += 1
                continue
            text = text[2:]
        while text.rstrip().endswith("\\") and k + 1 < len(raw):
            k += 1
            text = text.rstrip()[:-1] + " " + raw[k]
        logical.append((line_no, text, []))
        k += 1
    out: list[Command] = []
    for line_no, text, shown in logical:
        words = shlex.split(text, comments=True)
        cmd: list[str] = []
        for w in [*words, "&&"]:
            if w in ("&&", ";", "||"):
                if cmd:
                    out.append(Command(tuple(cmd), line_no, tuple(shown), _is_usage(cmd)))
                cmd = []
            else:
                cmd.append(w)
    return out


def usage_to_argv(argv: tuple[str, ...]) -> list[str]:
    """A usage line's words as one concrete command line, for parsing only.

    Brackets are dropped (``[--seed S]`` becomes ``--seed S``), the first of
    alternatives is kept (``nodal|ngspice|ideal`` becomes ``nodal``;
    ``--resume | --overwrite`` becomes ``--resume``), and a placeholder given
    as an option's value (``--cells N``, ``--from T0``) becomes ``1``.
    """
    words = [w.replace("[", "").replace("]", "") for w in argv]
    words = [w for w in words if w]
    out: list[str] = []
    skip = False
    for w in words:
        if skip:
            skip = False
            continue
        if w == "|":
            skip = True
            continue
        w = w.split("|")[0]
        after_option = bool(out) and out[-1].startswith("-")
        out.append("1" if after_option and _PLACEHOLDER.match(w) else w)
    return out


def is_placeholder_path(text: str) -> bool:
    """Whether a path is a placeholder (``DIR/config.toml``, ``DATA.csv``, ``CARD``)."""
    return any(_PLACEHOLDER.match(Path(part).stem) for part in Path(text).parts)


_CODE_SPAN = re.compile(r"`([^`]+)`")
_FENCED = re.compile(r"(?ms)^[ \t]*(`{3,}|~{3,}).*?^[ \t]*\1[ \t]*$")


def inline_commands(path: Path, root: Path) -> list[tuple[str, Command]]:
    """The command lines written as inline code in ``path``'s prose: ``(path, command)``.

    A code span counts as a command line when it is an ``xbar`` command with its
    ``--out`` (``xbar run CONFIG --out DIR``; ``xbar sweep`` or ``xbar netlist
    --schedule`` is only a mention) or runs a script (``python benchmarks/...``).
    A span may wrap over lines; the command's line is where it starts.
    """
    rel = path.relative_to(root).as_posix()
    text = path.read_text(encoding="utf-8")
    text = _FENCED.sub(lambda m: "\n" * m[0].count("\n"), text)  # keep the line numbers
    out = []
    for m in _CODE_SPAN.finditer(text):
        words = m[1].split()
        if not words:
            continue
        is_xbar = words[0] == "xbar" and "--out" in words
        is_script = words[0] == "python" and len(words) > 1 and words[1].endswith(".py")
        if is_xbar or is_script:
            line = text.count("\n", 0, m.start()) + 1
            argv = tuple(shlex.split(" ".join(words).replace("$(", "").replace(")", "")))
            out.append((rel, Command(argv, line, (), _is_usage(list(argv)))))
    return out
