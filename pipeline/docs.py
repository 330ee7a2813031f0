"""The README's generated references: the config keys and the dataset schemas.

``python -m tyreroad.pipeline.docs`` prints one Markdown table per TOML table (key, default, units,
meaning), from :meth:`tyreroad.config.Section.keys_doc`, so the reference cannot drift from the
code; ``python -m tyreroad.pipeline.docs --update README.md`` rewrites the parts of the README
between the ``<!-- config-reference:start -->`` / ``<!-- config-reference:end -->`` markers and
the ``<!-- dataset-reference:start -->`` / ``<!-- dataset-reference:end -->`` markers (the
latter from :func:`tyreroad.schema.reference`, the schema every reader and writer uses).
"""

from __future__ import annotations

import ast
import dataclasses
import sys
import typing
from pathlib import Path

from tyreroad.config import Section
from tyreroad.ncio import write_text
from tyreroad.pipeline.config import SECTIONS


def _nested(cls: type[Section]) -> list[type[Section]]:
    out = []
    for hint in typing.get_type_hints(cls).values():
        for tp in (hint, *typing.get_args(hint)):
            if isinstance(tp, type) and issubclass(tp, Section) and tp not in out:
                out.append(tp)
    return out


def sections() -> list[type[Section]]:
    """Every section class in reading order, nested tables after their parent."""
    out: list[type[Section]] = []
    for cls in SECTIONS.values():
        out.append(cls)
        out += [sub for sub in _nested(cls) if sub not in out]
    return out


def _toml_value(text: str) -> str:
    """A default as it would be written in TOML (keys_doc gives Python reprs)."""
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return f"`{text}`"
    if value is None:
        return "(unset)"
    if isinstance(value, str) and value.startswith("[") and value.endswith("]"):
        return f"table `{value}`"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, tuple | list):
        return "`[" + ", ".join(_toml_value(repr(v)).strip("`") for v in value) + "]`"
    return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(cls: type[Section]) -> str:
    """A Markdown table of one section."""
    doc = (cls.__doc__ or "").strip().splitlines()[0]
    lines = [
        f"#### `[{cls.NAME}]`",
        "",
        doc,
        "",
        "| key | default | units | meaning |",
        "|---|---|---|---|",
    ]
    meta = {f.name: f.metadata for f in dataclasses.fields(cls)}
    for key, default, units, text in cls.keys_doc():
        choices = meta[key].get("choices")
        if choices:
            text += " (one of " + ", ".join(f'"{c}"' for c in choices) + ")"
        lines.append(
            f"| `{key}` | {_cell(_toml_value(default))} | {_cell(units)} | {_cell(text)} |"
        )
    return "\n".join(lines)


def reference() -> str:
    """All tables, separated by blank lines."""
    return "\n\n".join(table(cls) for cls in sections()) + "\n"


START, END = "<!-- config-reference:start -->", "<!-- config-reference:end -->"
DATASET_START, DATASET_END = "<!-- dataset-reference:start -->", "<!-- dataset-reference:end -->"


def generated_blocks() -> dict[tuple[str, str], str]:
    """Each generated README block by its (start, end) markers."""
    from tyreroad.schema import reference as dataset_reference

    return {(START, END): reference(), (DATASET_START, DATASET_END): dataset_reference()}


def updated(text: str) -> str:
    """The text with every generated block between its markers replaced by the current one.

    Parameters
    ----------
    text : str
        The README's text.

    Returns
    -------
    str
        The text with the config reference (and the other generated blocks) regenerated.

    Raises
    ------
    SystemExit
        A pair of markers is missing.
    """
    for (start, end), body in generated_blocks().items():
        if start not in text or end not in text:
            raise SystemExit(f"no {start} ... {end} markers")
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{start}\n\n{body}\n{end}{tail}"
    return text


def update(path: Path) -> None:
    """Rewrite the generated blocks of the README (atomically).

    Parameters
    ----------
    path : Path
        The README.

    Raises
    ------
    SystemExit
        When a pair of markers is missing.
    """
    text = path.read_text()
    try:
        new = updated(text)
    except SystemExit as exc:
        raise SystemExit(f"{path}: {exc}") from None
    if new != text:
        write_text(path, new)


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--update":
        update(Path(sys.argv[2]))
    else:
        print(reference(), end="")
