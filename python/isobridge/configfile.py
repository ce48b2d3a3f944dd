"""Configuration files read as data, never as code: the hyperparameter YAML files of ``isobridge
train``, ``isobridge tune designs`` and ``python -m isobridge.zoo``.

- :func:`read_yaml`: a regular file of at most :data:`MAX_CONFIG_BYTES`, UTF-8, parsed by PyYAML's
  safe loader with aliases refused (a few hundred bytes of nested aliases otherwise expand to
  gigabytes when the document is copied, printed or written back);
- :func:`literal_call`: the zoo's strings such as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``
  read as a call of ``dict`` with literal arguments and a few known names, without evaluating them;
- :func:`short`: a value as it may appear in an error message (bounded).
"""

from __future__ import annotations

import ast
import os
from typing import Any, Mapping

#: The largest configuration file read, bytes (the shipped ones are about 2 kB).
MAX_CONFIG_BYTES = 1 << 20


def short(v: Any, limit: int = 80) -> str:
    """``repr(v)``, cut to ``limit`` characters (a crafted value must not make a huge message)."""
    try:
        text = repr(v)
    except RecursionError:
        text = f"<a deeply nested {type(v).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def file_problem(path: str, limit: int) -> str | None:
    """Why ``path`` cannot be read as a regular file of at most ``limit`` bytes (a FIFO blocks, a
    device never ends), or None: the check every file a user hands in passes first."""
    import stat

    try:
        st = os.stat(path)
    except OSError as e:
        return "no such file" if isinstance(e, FileNotFoundError) else f"cannot read ({e.strerror or e})"
    if not stat.S_ISREG(st.st_mode):
        return "not a regular file (a folder, device or pipe)"
    if st.st_size > limit:
        return f"{st.st_size} bytes, more than the {limit}-byte limit"
    return None


def read_yaml(path: str | os.PathLike[str], what: str = "--config") -> Any:
    """The document of the YAML file ``path``; every problem is a ValueError naming the file (and
    the line, where YAML gives one)."""
    import yaml

    path = os.fspath(path)
    problem = file_problem(path, MAX_CONFIG_BYTES)
    if problem:
        raise ValueError(f"{what} {path}: {problem}")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as e:
        raise ValueError(f"{what} {path}: cannot read ({e.strerror or e})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text (byte {e.start})") from None
    try:
        for token in yaml.scan(text, Loader=yaml.SafeLoader):
            if isinstance(token, (yaml.AliasToken, yaml.AnchorToken)):
                line = token.start_mark.line + 1
                raise ValueError(f"{path}, line {line}: YAML anchors and aliases (&name, *name) are not accepted in a configuration file; "
                                 "write the values out")
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f", line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e)
        raise ValueError(f"{path}{where}: not valid YAML ({short(problem, 200)})") from None
    except RecursionError:
        raise ValueError(f"{path}: YAML nested too deeply") from None


def literal_call(text: str, where: str, names: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``dict(key=value, ...)`` as a string, read without evaluating it: each value a Python literal
    (numbers, strings, lists, dicts, booleans, None) or one of ``names`` (e.g. ``nn.ReLU``), which
    maps to what is returned for it. ``where`` names the setting in the error."""
    names = dict(names or {})
    allowed = f" or one of {', '.join(names)}" if names else ""
    bad = ValueError(f"{where} {short(text)}: a string here must be dict(key=value, ...) with literal values{allowed} "
                     "(it is read, not evaluated)")
    if not isinstance(text, str) or len(text) > 10_000:
        raise bad
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except (SyntaxError, ValueError, RecursionError):
        raise bad from None
    if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args):
        raise bad
    out: dict[str, Any] = {}
    for kw in node.keywords:
        if kw.arg is None:
            raise bad
        name = ast.unparse(kw.value)
        if name in names:
            out[kw.arg] = names[name]
            continue
        try:
            out[kw.arg] = ast.literal_eval(kw.value)
        except (ValueError, TypeError, SyntaxError, RecursionError):
            raise bad from None
    return out


__all__ = ["MAX_CONFIG_BYTES", "file_problem", "literal_call", "read_yaml", "short"]
