"""Docs that run: every Python block and every ``uvms`` command of README.md and docs/*.md is
executed, or marked in the doc as not runnable with its reason, and every uvms module, function,
class, file, test and mission key a doc names exists (issue 36, item 4).

The rules (docs/reliability.md, "The docs run", says the same for the docs' authors):

* **Python.** Every ```` ```python ```` block runs. The blocks of one file run in order in one
  namespace (a later block may use what an earlier one defined), in a new interpreter whose
  working directory is a sandbox like the commands' (below); a failing block does not stop the
  later ones, each failure is reported.
* **Commands.** A ``uvms`` command is a line of a code block (fenced without a language or
  ``sh``, or indented) that starts with ``uvms`` (after an optional ``$ `` prompt, ``VAR=value``
  assignments and a ``.venv/bin/`` prefix) followed by a subcommand or ``--version``, and a
  backticked span of that form that also names an argument that is not an option:
  `uvms info robots/eelume` is a command, `uvms run --live` and `uvms info` are mentions. Each
  runs as a real process, through ``sh`` (quotes, pipes and assignments as a shell reads them),
  in the order of its file, in the file's sandbox: a temporary folder with links to the
  repository's config/, robots/, objects/ and examples/ and a ``.venv/bin/uvms`` of its own
  (this interpreter, this checkout), so that ``results/...`` is written there and a command reads
  what an earlier command of the same file wrote. A ``uvms run`` starts with its results folder
  absent (the docs name runs, not re-runs that ``--force`` would allow). A ``uvms run``,
  ``uvms info`` or ``uvms --version`` that reads only the repository and already ran in this
  module is not run again: the files it wrote then are copied into the sandbox. Passing is exit
  status 0.
* **Not runnable** (a synopsis such as `uvms run MISSION.yaml --out DIR`, a Dask cluster, an
  empty kernel cache, a campaign too long for the suite) is marked in the doc, with the reason:
  ``<!-- not run: REASON -->`` alone on the last line before a code block (the whole block), a
  shell comment ending a command's line in a code block that contains ``not run: REASON``, or
  ``<!-- not run: REASON -->`` right after the closing backtick of a command in backticks. A
  marker without a reason, or one that marks no command or block, is an error. Any other
  command is run: an unmarked synopsis fails.
* **Names.** A backticked span (and a word of a plain code block, for paths) is checked when it
  is a dotted ``uvms.`` name (the module imports, each attribute exists; call arguments are
  ignored), a path under uvms/, tools/, config/, robots/, objects/, examples/, tests/ or docs/
  (it exists; ``<name>`` matches any name; ``path.py:name`` defines ``name``),
  ``Class.attribute`` of a class defined in uvms (a class attribute, a declared field or an
  attribute its methods set), ``robot.method(...)`` of ``uvms.model.robot.Robot`` (the variable
  of the docs' examples) or a test name ``test_...`` (a test function of tests/; ``test_x_...``
  a prefix of one). Every relative link target exists.
* **Mission keys.** A key a doc sets, ``--set KEY=VALUE`` or ``KEY=VALUE`` in backticks or in a
  command line, with a dotted KEY under a top-level mission key, is declared: walked through
  the mission's schema (a task, controller or cooperation entry by the schemas of every built-in
  type). A backticked key alone is not checked: ``robots.R.plant`` cannot be told from a log key
  (``object.pos``) or a summary key (``robots.<name>.gain_warnings``) without a list of
  exceptions. docs/missions.md is the schemas' own rendering (tests/test_mission_reference.py).

``KNOWN_DRIFT`` lists what is known to fail, per file, with the reason; a listed failure that no
longer fails is an error too, so the list only shrinks. Empty it to check every doc in full.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import json
import os
import pkgutil
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DOC_IDS = [str(d.relative_to(ROOT)) for d in DOCS]
LINKED = ("config", "robots", "objects", "examples")  # what the commands read, linked into a sandbox
PATH_ROOTS = ("uvms", "tools", "config", "robots", "objects", "examples", "tests", "docs")

# What is known to fail, per file: {file: {item: reason}}, an item as the failure lists it
# (empty: every doc runs in full).
KNOWN_DRIFT: dict[str, dict[str, str]] = {}

NOT_RUN = re.compile(r"<!--\s*not run:(.*?)-->", re.S)
LINE_NOT_RUN = re.compile(r"\s#.*?\bnot run:(.*)$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")
SPAN = re.compile(r"(`+)(.+?)\1", re.S)
ASSIGNMENT = re.compile(r"^[A-Za-z_]\w*=\S*$")


# -- reading a doc ------------------------------------------------------------------------------
@dataclasses.dataclass
class Block:
    """A code block: its language ('' for none, 'indented' for an indented block), its first line
    of code (1-based) and its lines."""

    doc: str
    line: int
    lang: str
    lines: list[str]
    reason: str | None  # the block's <!-- not run: ... --> marker


@dataclasses.dataclass
class Span:
    doc: str
    line: int
    text: str
    reason: str | None  # a <!-- not run: ... --> right after it


@dataclasses.dataclass
class Command:
    doc: str
    line: int
    text: str  # as the shell reads it (prompt and trailing comment removed)
    reason: str | None


class DocError(Exception):
    """A marker that marks nothing, or has no reason."""


def _reason(text: str, where: str) -> str:
    reason = " ".join(text.split())
    if not reason:
        raise DocError(f"{where}: a 'not run' marker without a reason")
    return reason


def parse(doc: str, text: str | None = None) -> tuple[tuple[Block, ...], tuple[Span, ...]]:
    """The code blocks and the backticked spans of prose of ``doc`` (the file, or ``text``)."""
    return _parse_file(doc) if text is None else _parse(doc, text)


@cache
def _parse_file(doc: str) -> tuple[tuple[Block, ...], tuple[Span, ...]]:
    return _parse(doc, (ROOT / doc).read_text())


def _parse(doc: str, text: str) -> tuple[tuple[Block, ...], tuple[Span, ...]]:
    lines = text.splitlines()
    blocks: list[Block] = []
    prose: list[tuple[int, str]] = []  # (line number, text) of every line outside code
    pending: tuple[int, str] | None = None  # a block marker waiting for its block
    i = 0
    while i < len(lines):
        line = lines[i]
        m = FENCE.match(line)
        indented = line.startswith("    ") and line.strip() and (i == 0 or not lines[i - 1].strip())
        if m or indented:
            reason = None
            if pending is not None:
                reason = pending[1]
                pending = None
            if m:
                indent, fence, lang = m.groups()
                j = i + 1
                while j < len(lines) and not lines[j].strip().startswith(fence):
                    j += 1
                body = [x[len(indent):] if x.startswith(indent) else x.lstrip() for x in lines[i + 1:j]]
                blocks.append(Block(doc, i + 2, lang, body, reason))
                i = j + 1
            else:
                j = i
                while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                    j += 1
                while not lines[j - 1].strip():
                    j -= 1
                blocks.append(Block(doc, i + 1, "indented", [x[4:] for x in lines[i:j]], reason))
                i = j
            continue
        if line.strip():
            if pending is not None:
                raise DocError(f"{doc}:{pending[0]}: a 'not run' marker before no code block")
            marker = NOT_RUN.fullmatch(line.strip())
            if marker:
                pending = (i + 1, _reason(marker.group(1), f"{doc}:{i + 1}"))
                i += 1
                continue
        prose.append((i + 1, line))
        i += 1
    if pending is not None:
        raise DocError(f"{doc}:{pending[0]}: a 'not run' marker before no code block")
    return tuple(blocks), tuple(_spans(doc, prose))


def _spans(doc: str, prose: list[tuple[int, str]]) -> list[Span]:
    """Backticked spans of each paragraph (a span may run over a line break; in a table a span's
    ``\\|`` is ``|``), each with the marker that follows it, if any."""
    spans = []
    paragraphs: list[list[tuple[int, str]]] = [[]]
    for n, line in prose:
        if line.strip():
            paragraphs[-1].append((n, line))
        elif paragraphs[-1]:
            paragraphs.append([])
    for para in paragraphs:
        if not para:
            continue
        text = "\n".join(line for _, line in para)
        starts = [0]
        for _, line in para:
            starts.append(starts[-1] + len(line) + 1)
        ends, inside = set(), []
        for m in SPAN.finditer(text):
            inside.append(range(m.start(), m.end()))
            line = para[max(k for k in range(len(para)) if starts[k] <= m.start())][0]
            after = NOT_RUN.match(text, m.end())
            reason = _reason(after.group(1), f"{doc}:{line}") if after else None
            spans.append(Span(doc, line, " ".join(m.group(2).replace("\\|", "|").split()), reason))
            ends.add(m.end())
        for m in NOT_RUN.finditer(text):  # a marker right after a span, nowhere else (but quoted)
            if m.start() not in ends and not any(m.start() in r for r in inside):
                raise DocError(f"{doc}:{para[0][0]}: a 'not run' marker that follows no span: {m.group(0)}")
    return spans


# -- commands -----------------------------------------------------------------------------------
@cache
def _subcommands() -> frozenset[str]:
    from uvms.app.cli import COMMAND_MODULES

    return frozenset(COMMAND_MODULES)


def _words(text: str) -> list[str] | None:
    try:
        return shlex.split(text)
    except ValueError:
        return None


def _uvms_words(text: str) -> list[str] | None:
    """The words after ``uvms`` if ``text`` is a uvms command line (assignments and a
    ``.venv/bin/`` prefix allowed before it), else None."""
    words = _words(text)
    if not words:
        return None
    while words and ASSIGNMENT.match(words[0]):
        words = words[1:]
    if not words or words[0] not in ("uvms", ".venv/bin/uvms"):
        return None
    rest = words[1:]
    if rest[:1] == ["--version"] or (rest and rest[0] in _subcommands()):
        return rest
    return None


def commands(doc: str, text: str | None = None) -> list[Command]:
    """Every uvms command of ``doc`` (the file, or ``text``), in the order of the file."""
    blocks, spans = parse(doc, text)
    found = []
    for b in blocks:
        if b.lang not in ("", "indented", "sh", "bash", "shell", "console"):
            continue
        for k, raw in enumerate(b.lines):
            line = raw.strip()
            if line.startswith("$ "):
                line = line[2:]
            m = LINE_NOT_RUN.search(line)
            reason = b.reason
            if m:
                reason = _reason(m.group(1), f"{doc}:{b.line + k}")
                line = line[:m.start()]
            line = _strip_comment(line)
            if _uvms_words(line) is not None:
                found.append(Command(doc, b.line + k, line, reason))
            elif m:
                raise DocError(f"{doc}:{b.line + k}: a 'not run' marker on a line that is no uvms command")
    for s in spans:
        words = _uvms_words(s.text)
        full = words is not None and (words[:1] == ["--version"]
                                      or any(not w.startswith("-") for w in words[1:]))
        if full:
            found.append(Command(doc, s.line, s.text, s.reason))
        elif s.reason is not None:
            raise DocError(f"{doc}:{s.line}: a 'not run' marker after `{s.text}`, which is no uvms command")
    return sorted(found, key=lambda c: c.line)


def _strip_comment(line: str) -> str:
    """``line`` without a trailing shell comment (a ``#`` after a blank, outside quotes)."""
    quote = None
    for k, ch in enumerate(line):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (k == 0 or line[k - 1].isspace()):
            return line[:k].strip()
    return line.strip()


def python_blocks(doc: str) -> list[Block]:
    return [b for b in parse(doc)[0] if b.lang == "python"]


# -- names --------------------------------------------------------------------------------------
DOTTED = re.compile(r"uvms(?:\.\w+)+")
CLASS_ATTRIBUTE = re.compile(r"([A-Z]\w*)\.(\w+)")
ROBOT_METHOD = re.compile(r"robot\.(\w+)\(")
TEST_NAME = re.compile(r"(test_\w+?)(\.\.\.)?")
PATH = re.compile(r"(?:\.\./)?((?:" + "|".join(PATH_ROOTS) + r")/[\w./<>*-]*)(?::(\w+))?")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)\s]*)?\)")


@cache
def _uvms_classes() -> dict[str, list[type]]:
    """Every class defined in uvms, by name (every module imported)."""
    import uvms

    found: dict[str, list[type]] = {}
    for info in pkgutil.walk_packages(uvms.__path__, "uvms."):
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if inspect.isclass(obj) and obj.__module__ == info.name:
                found.setdefault(obj.__name__, []).append(obj)
    return found


def _has_attribute(cls: type, name: str) -> bool:
    """A class attribute, a declared field (dataclass or annotation) or ``self.name`` set in a
    method of the class or of a base class."""
    if hasattr(cls, name):
        return True
    for base in cls.__mro__:
        if name in getattr(base, "__annotations__", {}):
            return True
        try:
            source = inspect.getsource(base)
        except (OSError, TypeError):
            continue
        if re.search(rf"\bself\.{name}\s*(?::[^=]+)?=(?!=)", source):
            return True
    return False


def _resolve_dotted(dotted: str) -> str | None:
    """None if ``uvms.a.b.c`` exists: the longest importable module, then attributes."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError as exc:
            if exc.name != ".".join(parts[:k]) and not ".".join(parts[:k]).startswith(exc.name or "?"):
                return f"importing {'.'.join(parts[:k])} failed: {exc}"
            continue
        for j, attr in enumerate(parts[k:], k):
            if hasattr(obj, attr):
                obj = getattr(obj, attr)
            elif inspect.isclass(obj) and _has_attribute(obj, attr):
                return None  # an instance attribute: nothing further to look into
            else:
                return f"{'.'.join(parts[:j])} has no '{attr}'"
        return None
    return f"no module {parts[0]}"


@cache
def _test_names() -> frozenset[str]:
    names = set()
    for path in (ROOT / "tests").glob("test_*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test_"):
                names.add(node.name)
    return frozenset(names)


def _defines(path: Path, name: str) -> bool:
    """The Python file defines ``name`` at its top level (a function, class or assignment)."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == name:
            return True
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, ast.AnnAssign) else []
        if any(isinstance(t, ast.Name) and t.id == name for t in targets):
            return True
    return False


def _check_path(path: str, name: str | None) -> str | None:
    pattern = re.sub(r"<[^>]*>", "*", path.rstrip("/"))
    matches = sorted(ROOT.glob(pattern)) if "*" in pattern else [ROOT / pattern]
    matches = [m for m in matches if m.exists()]
    if not matches:
        return f"{path} does not exist"
    if name is not None and not any(m.suffix == ".py" and _defines(m, name) for m in matches):
        return f"{path} defines no '{name}'"
    return None


def check_name(text: str) -> tuple[bool, str | None]:
    """(whether the span names something checked, what is wrong with it or None)."""
    m = DOTTED.match(text)
    if m and (m.end() == len(text) or text[m.end()] in "(["):
        return True, _resolve_dotted(m.group(0))
    m = CLASS_ATTRIBUTE.match(text)
    if m and (m.end() == len(text) or text[m.end()] in "([.") and m.group(1) in _uvms_classes():
        classes = _uvms_classes()[m.group(1)]
        if any(_has_attribute(c, m.group(2)) for c in classes):
            return True, None
        return True, f"{m.group(1)} ({', '.join(c.__module__ for c in classes)}) has no '{m.group(2)}'"
    m = ROBOT_METHOD.match(text)
    if m:
        from uvms.model.robot import Robot

        return True, None if _has_attribute(Robot, m.group(1)) else f"Robot has no '{m.group(1)}'"
    m = TEST_NAME.fullmatch(text)
    if m:
        name, prefix = m.groups()
        ok = any(t.startswith(name) for t in _test_names()) if prefix else name in _test_names()
        return True, None if ok else f"no test function {text} in tests/"
    errors, checked = [], False
    for word in text.split():
        m = PATH.fullmatch(word.rstrip(".,;:)"))
        if m:
            checked = True
            error = _check_path(*m.groups())
            if error:
                errors.append(error)
    return checked, "; ".join(errors) or None


ASSIGNED_KEY = re.compile(r"(?:^|\s|--set=?|')([a-z_]\w*(?:\.\w+|\[\d+\])+)=")


def mission_key_error(dotted: str) -> str | None:
    """None if the dotted mission key (``robots.eelume.tasks[0][0].gain``) is declared: walked
    through the mission's schema, a registry entry by the schemas of every built-in type of it."""
    from uvms.app.mission import MISSION
    from uvms.app.reference import REGISTRIES
    from uvms.schema import declared_schema

    schemas, walked = [MISSION], []
    for part in re.sub(r"\[\d+\]", "", dotted).split("."):
        if not schemas:
            return f"{'.'.join(walked)} has no keys below it"
        base = part[:-4] if part.endswith("_deg") else part
        found = [k for k in (s.find(part) or (s.find(base) if base != part and s.find(base) and
                                               s.find(base).angle else None) for s in schemas) if k]
        if not found:
            return f"no key '{part}' in {' or '.join(s.title for s in schemas)}"
        walked.append(part)
        schemas = [k.schema for k in found if k.schema is not None]
        for k in found:
            if k.registry:
                schemas += [declared_schema(cls) for cls in REGISTRIES[k.registry][1].values()
                            if declared_schema(cls) is not None]
    return None


def _assigned_keys(text: str) -> list[str]:
    """The mission keys a span or command sets: ``--set KEY=VALUE`` and ``KEY=VALUE`` with a
    dotted KEY under a top-level mission key."""
    from uvms.app.mission import MISSION

    return [m.group(1) for m in ASSIGNED_KEY.finditer(text) if MISSION.find(m.group(1).split(".")[0])]


def names(doc: str) -> list[tuple[int, str, str | None]]:
    """(line, span, error) for every checked name of ``doc``, and every relative link target."""
    out = []
    for s in parse(doc)[1]:
        checked, error = check_name(s.text)
        if checked:
            out.append((s.line, s.text, error))
    for b in parse(doc)[0]:  # the paths of plain code blocks (a layout, a command line)
        if b.lang in ("", "indented"):
            for k, line in enumerate(b.lines):
                for word in line.split():
                    m = PATH.fullmatch(word.rstrip(".,;:)"))
                    if m:
                        out.append((b.line + k, m.group(0), _check_path(*m.groups())))
    for line, text in [(s.line, s.text) for s in parse(doc)[1]] + [(c.line, c.text) for c in commands(doc)]:
        for key in _assigned_keys(text):
            out.append((line, key, mission_key_error(key)))
    for n, line in enumerate((ROOT / doc).read_text().splitlines(), 1):
        for m in LINK.finditer(line):
            target = m.group(1)
            if "://" in target or target.startswith("mailto:"):
                continue
            exists = ((ROOT / doc).parent / target).exists()
            out.append((n, f"]({target})", None if exists else f"the link target {target} does not exist"))
    return out


# -- running ------------------------------------------------------------------------------------
def make_sandbox(where: Path) -> Path:
    """A working folder with the repository's inputs linked and a ``.venv/bin/uvms`` that runs
    this checkout's uvms with this interpreter."""
    where.mkdir(parents=True, exist_ok=True)
    for name in LINKED:
        (where / name).symlink_to(ROOT / name)
    bin_dir = where / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    shim = bin_dir / "uvms"
    shim.write_text(f'#!/bin/sh\nexec {shlex.quote(sys.executable)} -m uvms.app.cli "$@"\n')
    shim.chmod(0o755)
    return where


def sandbox_env(sandbox: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["PATH"] = os.pathsep.join([str(sandbox / ".venv" / "bin"), env.get("PATH", "")])
    env["MPLBACKEND"] = "Agg"
    return env


def _written(sandbox: Path) -> dict[str, tuple[int, int]]:
    """Every file a command may have written in the sandbox: (size, mtime) by relative path."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(sandbox):
        if Path(dirpath) == sandbox:
            dirnames[:] = [d for d in dirnames if d not in LINKED and d != ".venv"]
        for f in filenames:
            p = Path(dirpath) / f
            st = p.stat()
            out[str(p.relative_to(sandbox))] = (st.st_size, st.st_mtime_ns)
    return out


_VALUED = {"--out", "--duration", "--dt", "--set", "--checkpoint-every", "--mission", "--beta", "--fps",
           "--format", "--workers", "--scheduler"}


def _arguments(words: list[str]) -> tuple[list[str], dict[str, str]]:
    """The positional arguments and the last value of each option taking one."""
    positional, options = [], {}
    k = 0
    while k < len(words):
        w = words[k]
        if w.startswith("--") and "=" in w:
            options[w.split("=", 1)[0]] = w.split("=", 1)[1]
        elif w in _VALUED and k + 1 < len(words):
            options[w] = words[k + 1]
            k += 1
        elif not w.startswith("-"):
            positional.append(w)
        k += 1
    return positional, options


def _results_folder(words: list[str]) -> str | None:
    """The folder a ``uvms run`` writes (None for other commands)."""
    if words[:1] != ["run"]:
        return None
    positional, options = _arguments(words[1:])
    if "--out" in options:
        return options["--out"]
    return str(Path("results") / Path(positional[0]).stem) if positional else None


def _reusable(text: str) -> bool:
    """A ``uvms run``, ``uvms info`` or ``uvms --version`` that reads the repository only (no
    assignment, no pipe or redirection): its files may be copied from another file's sandbox
    instead of running it again."""
    words = _words(text)
    if not words or words[0] not in ("uvms", ".venv/bin/uvms") or set("|&;<>") & set(text):
        return False
    words = words[1:]
    if words == ["--version"]:
        return True
    if words[:1] not in (["run"], ["info"]):
        return False
    positional, options = _arguments(words[1:])
    inputs = positional + ([options["--mission"]] if "--mission" in options else [])
    return all(Path(p).parts[0] in LINKED for p in inputs)


def run_command(cmd: Command, sandbox: Path, done: dict[str, dict[str, Path]], store: Path) -> str | None:
    """Run one command in ``sandbox``; None if it passed, else what went wrong. ``done`` maps a
    reusable command to the files it wrote (copies in ``store``)."""
    words = _uvms_words(cmd.text)
    folder = _results_folder(words)
    if folder is not None:
        shutil.rmtree(sandbox / folder, ignore_errors=True)
    key = shlex.join(words) if _reusable(cmd.text) else None
    if key in done:
        for rel, copy in done[key].items():
            (sandbox / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(copy, sandbox / rel)
        return None
    before = _written(sandbox)
    p = subprocess.run(["sh", "-c", cmd.text], cwd=sandbox, env=sandbox_env(sandbox), capture_output=True,
                       text=True, timeout=900)
    if p.returncode != 0:
        tail = "\n".join((p.stdout + p.stderr).strip().splitlines()[-8:])
        return f"exit status {p.returncode}:\n{textwrap.indent(tail, '    ')}"
    if key is not None:
        after = _written(sandbox)
        files = {}
        for rel, stat in after.items():
            if before.get(rel) != stat:
                copy = store / str(len(done)) / rel
                copy.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(sandbox / rel, copy)
                files[rel] = copy
        done[key] = files
    return None


DRIVER = r'''
import json, sys, traceback
blocks = json.load(open(sys.argv[1]))
namespace = {"__name__": "__main__"}
failed = {}
for block in blocks:
    try:
        exec(compile(block["source"], block["where"], "exec"), namespace)
    except BaseException:
        failed[block["id"]] = traceback.format_exc(limit=-3)
json.dump(failed, open(sys.argv[2], "w"))
'''


def run_python(doc: str, blocks: list[Block], sandbox: Path) -> dict[str, str]:
    """Run the blocks in order in one namespace, in a new interpreter: {block id: traceback}."""
    spec = [{"id": f"python: block {k}", "where": doc, "source": "\n" * (b.line - 1) + "\n".join(b.lines)}
            for k, b in enumerate(blocks, 1)]
    (sandbox / ".blocks.json").write_text(json.dumps(spec))
    p = subprocess.run([sys.executable, "-c", DRIVER, ".blocks.json", ".failed.json"], cwd=sandbox,
                       env=sandbox_env(sandbox), capture_output=True, text=True, timeout=600)
    if not (sandbox / ".failed.json").exists():
        return {"python": f"the interpreter exited with {p.returncode}:\n{p.stderr[-2000:]}"}
    return json.loads((sandbox / ".failed.json").read_text())


# -- the tests ----------------------------------------------------------------------------------
def _verdict(doc: str, kind: str, failures: dict[str, str]) -> None:
    """Fail on a failure KNOWN_DRIFT does not list, or on a listed one that passes now; xfail
    (visibly, with the reasons) when only listed ones fail."""
    known = {k: v for k, v in KNOWN_DRIFT.get(doc, {}).items() if k.startswith(kind + ":")}
    problems = [f"{k}\n{textwrap.indent(v, '    ')}" for k, v in failures.items() if k not in known]
    problems += [f"{k}: passes now; remove it from KNOWN_DRIFT" for k in known if k not in failures]
    assert not problems, f"{doc}:\n" + "\n".join(problems)
    if known:
        pytest.xfail(f"{doc}: known drift, KNOWN_DRIFT: " + "; ".join(f"{k} ({v})" for k, v in known.items()))


def _docs_with(select) -> list[str]:
    out = []
    for doc in DOC_IDS:
        try:
            if select(doc):
                out.append(doc)
        except DocError:
            out.append(doc)  # the test reports it
    return out


def test_a_marker_needs_a_reason_and_something_to_mark(tmp_path):
    """A 'not run' marker without a reason, or marking nothing that runs, is an error; an
    unmarked synopsis is run, and fails."""
    with pytest.raises(DocError, match="without a reason"):
        commands("x.md", "`uvms view DIR`<!-- not run: -->\n")
    with pytest.raises(DocError, match="no uvms command"):
        commands("x.md", "`uvms run --live`<!-- not run: a browser -->\n")
    with pytest.raises(DocError, match="follows no span"):
        commands("x.md", "A sentence <!-- not run: why --> and more.\n")
    with pytest.raises(DocError, match="before no code block"):
        commands("x.md", "<!-- not run: why -->\n\nA paragraph.\n")
    with pytest.raises(DocError, match="no uvms command"):
        commands("x.md", "    make run  # not run: make\n")
    doc = textwrap.dedent("""\
        A paragraph.

            uvms info robots/eelume   # links
            uvms run M.yaml  # not run: a synopsis

        `uvms view DIR`<!-- not run: a synopsis --> and `uvms run --live`, `uvms info`.

        <!-- not run: a cluster -->
        ```
        dask scheduler
        uvms campaign FILE --scheduler tcp://h:1
        ```
        """)
    assert [(c.line, c.text, c.reason) for c in commands("x.md", doc)] == [
        (3, "uvms info robots/eelume", None), (4, "uvms run M.yaml", "a synopsis"),
        (6, "uvms view DIR", "a synopsis"), (11, "uvms campaign FILE --scheduler tcp://h:1", "a cluster")]
    synopsis = Command("x.md", 1, "uvms run MISSION.yaml", None)
    error = run_command(synopsis, make_sandbox(tmp_path / "s"), {}, tmp_path)
    assert error is not None and "exit status 2" in error and "MISSION.yaml" in error


def test_the_markers_are_well_formed_and_every_command_is_found():
    """Every 'not run' marker has a reason and marks a block or command; the extraction finds
    what the README shows (so an extractor that finds nothing fails here)."""
    for doc in DOC_IDS:
        parse(doc)
        commands(doc)
    readme = [c.text for c in commands("README.md")]
    assert "uvms info robots/eelume" in readme and "uvms --version" in readme
    assert "uvms plot results/paper" in readme
    assert len(python_blocks("README.md")) == 1
    # and the markers are read: a synopsis is not run
    assert all(c.reason for c in commands("README.md") if "MISSION.yaml" in c.text)


@pytest.mark.parametrize("doc", _docs_with(python_blocks))
def test_the_python_blocks_run(doc, tmp_path):
    """The file's Python blocks run in order, in one namespace (those marked 'not run' left out)."""
    blocks = [b for b in python_blocks(doc) if b.reason is None]
    _verdict(doc, "python", run_python(doc, blocks, make_sandbox(tmp_path / "sandbox")))


@pytest.fixture(scope="module")
def reused(tmp_path_factory):
    """The commands that read only the repository, run once in this module: their files."""
    return {}, tmp_path_factory.mktemp("reused")


@pytest.mark.slow  # the docs' missions end to end: 147 s of CPU for all the files, warm (reliability.md)
@pytest.mark.parametrize("doc", _docs_with(commands))
def test_the_commands_run(doc, tmp_path, reused):
    """Every command runs (in order, in one sandbox per file) or carries a reason in the doc."""
    done, store = reused
    sandbox = make_sandbox(tmp_path / "sandbox")
    failures = {}
    for cmd in commands(doc):
        if cmd.reason is None:
            error = run_command(cmd, sandbox, done, store)
            if error is not None:
                key = f"command: {cmd.text}"
                failures[key] = "\n".join(filter(None, [failures.get(key), f"line {cmd.line}: {error}"]))
    _verdict(doc, "command", failures)


@pytest.mark.parametrize("doc", DOC_IDS)
def test_the_names_exist(doc):
    """Every uvms module, function, class attribute, file, test and link a doc names exists."""
    failures: dict[str, str] = {}
    for n, text, error in names(doc):
        if error:
            failures.setdefault(f"name: `{text}`", f"line {n}: {error}")
    _verdict(doc, "name", failures)
