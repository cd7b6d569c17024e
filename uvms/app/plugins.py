"""User plugins: Python files or modules a mission imports before it is built.

A plugin registers what it defines with the registries' decorators
(:func:`uvms.control.tasks.register_task`, :func:`uvms.control.controllers.register_controller`,
:func:`uvms.control.cooperation.register_cooperation`); the mission then names them by ``type``
like the built-in ones. See docs/extending.md.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
import traceback
from pathlib import Path
from types import ModuleType

from ..config import Section


def _where(exc: BaseException, path: Path | None) -> str:
    """' (FILE:LINE)' of the innermost frame in the plugin, if any."""
    frames = traceback.extract_tb(exc.__traceback__)
    inside = [f for f in frames if path is None or Path(f.filename).resolve() == path]
    f = (inside or frames or [None])[-1]
    return f" ({f.filename}:{f.lineno})" if f is not None else ""


def load_plugin(entry: str, sec: Section, key: str) -> ModuleType:
    """Import one plugin: a ``.py`` file (relative to the mission's folder) or a module name."""
    if entry.endswith(".py") or "/" in entry:
        path = (sec.file.parent / entry).resolve()
        if not path.is_file():
            raise sec.fail(key, f"plugin file '{path}' does not exist")
        name = f"uvms_plugin_{path.stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"
        if name in sys.modules:
            return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            del sys.modules[name]
            raise sec.fail(key, f"plugin '{entry}' failed to load: {type(exc).__name__}: {exc}"
                           f"{_where(exc, path)}") from None
        return module
    try:
        return importlib.import_module(entry)
    except ModuleNotFoundError as exc:
        if exc.name == entry or entry.startswith(f"{exc.name}."):
            raise sec.fail(key, f"no module named '{entry}' (a plugin is a .py file relative to the "
                           "mission, or an importable module)") from None
        raise sec.fail(key, f"plugin '{entry}' failed to load: {exc}") from None
    except Exception as exc:
        raise sec.fail(key, f"plugin '{entry}' failed to load: {type(exc).__name__}: {exc}"
                       f"{_where(exc, None)}") from None


def load_plugins(sec: Section) -> list[str]:
    """Import the mission's ``plugins`` (a list), in order; returns them as given."""
    if "plugins" not in sec:
        return []
    entries = sec.list("plugins")
    for i, entry in enumerate(entries):
        if not isinstance(entry, str) or not entry:
            raise sec.fail(f"plugins[{i}]", f"expected a file name or a module name, found {entry!r}")
        load_plugin(entry, sec, f"plugins[{i}]")
    return list(entries)
