"""MkDocs hook: the input-file reference, generated from the schema at build time.

The page ``reference/input.md`` is rendered from the pydantic models of
:mod:`dissipy.config.schema` (``config_model()``: the registered pair styles and writers
included): every section and key, its type and constraints, its default, and its unit and
meaning, read from the comment the schema writes next to the field (``# [length]; ...``),
and the class docstring of each section. The per-pair tables (``[[pair.<style>]]``,
``[[dynamics.thermostat]]``) come from the parameter declarations, rendered by
:mod:`dissipy.forces.declare` (the same functions that keep the tables of ``input.md`` in
step). Nothing is written to the repository, so the page cannot go stale.

``python docs/hooks/input_reference.py`` prints the page.
"""

from __future__ import annotations

import ast
import inspect
import io
import re
import textwrap
import tokenize
import types
import typing
from functools import lru_cache

PAGE = "reference/input.md"

_UNIT = re.compile(r"\[([A-Za-z_][A-Za-z0-9_/^()*. -]*|1/[A-Za-z0-9_/^()*. -]+)\]")


# --------------------------------------------------------------------------- field comments
@lru_cache(maxsize=None)
def _class_comments(cls) -> dict:
    """``field -> comment text`` of a class statement: the comment block just above the
    field and the comment(s) at the end of its line(s)."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    comments = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = (tok.start[1], tok.string.lstrip("#").strip())
    lines = source.splitlines()
    tree = ast.parse(source)
    out = {}
    for node in tree.body[0].body:
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        above, row = [], node.lineno - 1
        while row in comments and lines[row - 1].lstrip().startswith("#"):
            above.insert(0, comments[row][1])
            row -= 1
        trailing = [comments[r][1] for r in range(node.lineno, node.end_lineno + 1)
                    if r in comments and not lines[r - 1].lstrip().startswith("#")]
        text = " ".join(above + trailing).strip()
        if text.startswith("noqa"):
            text = ""
        out[node.target.id] = text
    return out


def field_comment(model, name: str) -> str:
    """The schema's comment on field ``name`` of ``model`` (searched up its bases)."""
    for cls in model.__mro__:
        if name in cls.__dict__.get("__annotations__", {}):
            text = _class_comments(cls).get(name, "")
            if text:
                return text
    return ""


def split_unit(comment: str) -> tuple[str, str]:
    """``(unit, meaning)`` of a field comment: the first ``[dimension]`` is the unit."""
    matches = list(_UNIT.finditer(comment))
    if len(matches) != 1:     # none, or several (the columns of a file): left in the text
        return "", comment
    match = matches[0]
    unit = match[1].strip()
    text = (comment[:match.start()] + comment[match.end():]).strip()
    text = re.sub(r"\s+([;,.)])", r"\1", text)
    text = re.sub(r"^[;,]\s*", "", text).strip()
    text = re.sub(r"\(\s*\)", "", text).strip()
    return unit, text


def unit_text(unit: str) -> str:
    from dissipy.forces import declare

    return declare.unit_text(unit) if unit else ""


# --------------------------------------------------------------------------------- types
def _is_model(tp) -> bool:
    from pydantic import BaseModel

    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _constraints(metadata) -> dict:
    """``{"gt": 0, "min_length": 3, ..., "broadcast": True}`` from pydantic metadata."""
    from pydantic.fields import FieldInfo

    out = {}
    for item in metadata:
        if isinstance(item, FieldInfo):
            out.update(_constraints(item.metadata))
            continue
        for attr in ("gt", "ge", "lt", "le", "min_length", "max_length"):
            if hasattr(item, attr) and getattr(item, attr) is not None:
                out[attr] = getattr(item, attr)
        func = getattr(item, "func", None)
        if func is not None and getattr(func, "__name__", "") == "_broadcast3":
            out["broadcast"] = True
    return out


def _unwrap(tp, metadata=()):
    """``(type, constraints)``, Annotated layers folded into the constraints."""
    cons = _constraints(metadata)
    while typing.get_origin(tp) is typing.Annotated:
        args = typing.get_args(tp)
        tp = args[0]
        extra = _constraints(args[1:])
        cons = {**extra, **cons}
    return tp, cons


def _bound_text(cons) -> str:
    parts = []
    for key, sign in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
        if key in cons:
            value = cons[key]
            value = f"2^{value.bit_length() - 1}" if isinstance(value, int) and value > 4096 \
                and value & (value - 1) == 0 else value
            parts.append(f"{sign} {value}")
    return ", ".join(parts)


def _union_args(tp):
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return list(typing.get_args(tp))
    return None


def type_text(tp, metadata=(), plural=False, link=None) -> str:
    """Human-readable type of a field annotation (``3 numbers > 0``)."""
    from dissipy.input_types import TypePair, TypeSelector

    if tp == TypePair:
        return "type pair" if not plural else "type pairs"
    tp, cons = _unwrap(tp, metadata)
    args = _union_args(tp)
    if args is not None:
        parts = [type_text(a, plural=plural, link=link) for a in args if a is not type(None)]
        return " or ".join(dict.fromkeys(parts))
    if typing.get_origin(tp) is typing.Literal:
        return ", ".join(_toml(v) for v in typing.get_args(tp))
    if _is_model(tp):
        return link(tp) if link else "table"
    origin = typing.get_origin(tp)
    if origin is list:
        (item,) = typing.get_args(tp)
        lo, hi = cons.get("min_length"), cons.get("max_length")
        inner = type_text(item, plural=True, link=link)
        if item == TypeSelector and lo == hi == 2:
            return "type pair"
        if lo is not None and lo == hi:
            text = f"{lo} {inner}"
            if cons.get("broadcast"):
                text += f" (or one {type_text(item, link=link)} for all {lo})"
            return text
        text = f"list of {inner}"
        if lo and hi:
            text += f" ({lo} to {hi})"
        elif lo and lo > 1:
            text += f" (at least {lo})"
        elif lo == 1:
            text = f"non-empty {text}"
        return text
    if origin is dict:
        key, value = typing.get_args(tp)
        return f"table name → {type_text(value, link=link)}"
    names = {float: ("number", "numbers"), int: ("integer", "integers"),
             bool: ("bool", "bools"), str: ("string", "strings")}
    base = names.get(tp, (getattr(tp, "__name__", str(tp)),) * 2)[1 if plural else 0]
    if tp is str and cons.get("min_length"):
        base = "non-empty " + base
    bound = _bound_text(cons)
    return f"{base} {bound}" if bound else base


def _toml(value) -> str:
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, (list, tuple)):
        inner = ", ".join(_toml(v).strip("`") for v in value)
        return f"`[{inner}]`"
    if isinstance(value, dict):
        return "`{}`" if not value else f"`{value}`"
    return f"`{value!r}`"


def default_text(field) -> str:
    from pydantic_core import PydanticUndefined

    if field.is_required():
        return "required"
    default = field.default
    if default is PydanticUndefined and field.default_factory is not None:
        default = field.default_factory()
    if default is None:
        return "not set"
    if _is_model(type(default)):
        return "(section defaults)"
    if isinstance(default, (list, dict)) and not default:
        return "none" if isinstance(default, list) else "`{}`"
    return _toml(default)


# ------------------------------------------------------------------------------ sections
def _declared_params(model):
    """The ``PARAMS`` a per-pair model was generated from (``schema.pair_model``)."""
    from dissipy.forces import DPDEThermostat, DPDThermostat, pair_style

    name = model.__name__
    if name == "ThermostatPair":
        return DPDThermostat.PARAMS
    if name == "DPDEThermostatPair":
        return DPDEThermostat.PARAMS
    if name.startswith("Pair_"):
        return pair_style(name[len("Pair_"):]).PARAMS
    return None


def _models_in(tp):
    """``(kind, [models])`` of a field: kind is "table", "array" or "named" (``dict``)."""
    tp, _ = _unwrap(tp)
    args = _union_args(tp)
    if args is not None:
        found = [_models_in(a) for a in args if a is not type(None)]
        found = [f for f in found if f[1]]
        if len(found) == 1:
            return found[0]
        models = [m for f in found for m in f[1]]
        return ("table", models) if models else (None, [])
    if _is_model(tp):
        return "table", [tp]
    origin = typing.get_origin(tp)
    if origin is list:
        kind, models = _models_in(typing.get_args(tp)[0])
        return ("array", models) if models else (None, [])
    if origin is dict:
        kind, models = _models_in(typing.get_args(tp)[1])
        return ("named", models) if models else (None, [])
    return None, []


def _discriminator(models) -> str | None:
    """The key whose single literal value tells the variants apart."""
    if len(models) < 2:
        return None
    common = set(models[0].model_fields)
    for m in models[1:]:
        common &= set(m.model_fields)
    for key in models[0].model_fields:
        if key in common and all(
                typing.get_origin(m.model_fields[key].annotation) is typing.Literal
                and len(typing.get_args(m.model_fields[key].annotation)) == 1 for m in models):
            return key
    return None


def _escape(text: str) -> str:
    """``<`` and ``>`` outside code spans as entities (``out/<input name>`` is not HTML)."""
    parts = re.split(r"(`+[^`]*`+)", text)
    return "".join(part if part.startswith("`") else
                   part.replace("<", "&lt;").replace(">", "&gt;") for part in parts)


def _anchor(path: str) -> str:
    return "input-" + re.sub(r"[^a-z0-9]+", "-", path.lower()).strip("-")


def _doc(model) -> str:
    """The docstring of a section: the nearest one written on the model or its bases."""
    from pydantic import BaseModel

    from dissipy.input_types import Strict

    for cls in model.__mro__:
        if cls in (Strict, BaseModel, object):
            break
        doc = cls.__dict__.get("__doc__")
        if doc and not _BOILERPLATE.match(doc):
            doc = inspect.cleandoc(doc)
            return re.sub(r":(?:class|func|mod|meth|data|attr):`~?([^`]+)`", r"`\1`", doc)
    return ""


#: the docstring ``create_model`` calls give the per-integrator models
_BOILERPLATE = re.compile(r"^``\[[^\]]+\]`` of ``\w+ = '")
#: keys the built-in writers' sections (dissipy.io.sections) declare without a comment
_NOTES = {("RDFOutput", "bins"): "number of bins between 0 and `r_max`",
          ("ProfilesOutput", "axis"): "axis the profiles are binned along"}


def _meaning(model, name: str, field) -> tuple[str, str]:
    """``(unit, meaning)`` of a key: its schema comment, else what its section says of it."""
    unit, text = split_unit(field_comment(model, name))
    if not text:
        for cls in model.__mro__:
            if name in cls.__dict__.get("__annotations__", {}):
                text = _NOTES.get((cls.__name__, name), "")
                doc = cls.__dict__.get("__doc__") or ""
                if not text and f"``{name}``" in doc and "\n" not in doc.strip():
                    text = doc.strip().rstrip(".")        # "fires every ``every`` steps"
                if text:
                    break
    if not text:
        kind, models = _models_in(field.annotation)
        if len(models) == 1 and _declared_params(models[0]) is None:
            text = _doc(models[0]).split("\n\n")[0].replace("\n", " ").rstrip(".")
        elif len(models) > 1 and (key := _discriminator(models)):
            text = f"one of {len(models)} forms, chosen by `{key}`"
    text = re.sub(r"\s+", " ", text).strip()
    text = re.sub(r"[,;]?\s*or:$", " (or the next key)", text).strip()
    if text == "(or the next key)":
        text = "or the next key"
    first = re.match(r"[a-z]+\b", text)
    if first and len(first[0]) > 1 and not text[first.end():].startswith(("(", "_", "'")):
        text = text[0].upper() + text[1:]
    return unit, text


class _Renderer:
    def __init__(self):
        self.out: list[str] = []
        self.seen: dict[type, str] = {}   # model -> the section path it was rendered under

    def title(self, path: str, kind: str) -> str:
        return f"[[{path}]]" if kind == "array" else f"[{path}]"

    def section(self, model, path: str, kind: str, level: int, note: str = "", first=None):
        heading = "#" * level
        title = self.title(path, kind) if path else "Top level"
        self.out += [f"{heading} `{title}` {{#{_anchor(path or 'top')}}}" if path
                     else f"{heading} Top level {{#{_anchor('top')}}}", ""]
        doc = _doc(model)
        if note:
            self.out += [note, ""]
        if doc:
            self.out += [_escape(doc), ""]
        if kind == "array":
            self.out += ["An array of tables: each `[[" + path + "]]` entry is one table "
                         "with these keys.", ""]
        if kind == "named":
            self.out += ["One table per name (`<type>`: a particle type of `system.types`).",
                         ""]
        params = _declared_params(model)
        self.seen.setdefault(model, path)
        if params is not None:
            from dissipy.forces import declare

            self.out += [declare.markdown_table(params), ""]
            return
        children = []
        rows = ["| Key | Type | Default | Units | Meaning |", "| --- | --- | --- | --- | --- |"]
        fields = list(model.model_fields.items())
        if first is not None:        # the key that selects a variant, first
            fields.sort(key=lambda item: item[0] != first)
        for name, field in fields:
            child_path = f"{path}.{name}" if path else name
            sub_kind, models = _models_in(field.annotation)
            if models:
                children.append((name, child_path, sub_kind, models))
            unit, meaning = _meaning(model, name, field)
            if name == first:
                meaning = "Selects this form"

            def link(m, _path=child_path, _kind=sub_kind):
                _path = f"{_path}.<type>" if _kind == "named" else _path
                target = self.seen.get(m, _path)
                if _declared_params(m) is not None or m in self.seen and target != _path:
                    return f"[table](#{_anchor(target)})"
                return f"[table](#{_anchor(_path)})"

            text = type_text(field.annotation, field.metadata, link=link)
            if field.description:
                meaning = (field.description + " " + meaning).strip()
            meaning = _escape(meaning).replace("|", "\\|")
            rows.append(f"| `{name}` | {text} | {default_text(field)} | {unit_text(unit)} | "
                        f"{meaning} |")
        if len(rows) > 2:
            self.out += rows + [""]
        for name, child_path, sub_kind, models in children:
            self.child(model, name, child_path, sub_kind, models, level + 1 if path else level)

    def child(self, parent, name, path, kind, models, level):
        if kind == "named":
            path = f"{path}.<type>"
        if len(models) == 1:
            model = models[0]
            if model in self.seen and self.seen[model] == path:
                self.out += [f"`{self.title(path, kind)}`: the keys [above](#{_anchor(path)}).",
                             ""]
                return
            if model in self.seen:
                self.out += [f"{'#' * level} `{self.title(path, kind)}` {{#{_anchor(path)}}}",
                             "", f"The same keys as [`{self.title(self.seen[model], kind)}`]"
                             f"(#{_anchor(self.seen[model])}).", ""]
                return
            if model.__name__ == "Pair":
                self.pair_section(path, level)
                self.seen[model] = path
                return
            self.section(model, path, kind, level)
            return
        key = _discriminator(models)
        title = self.title(path, kind)
        values = [typing.get_args(m.model_fields[key].annotation)[0] for m in models]
        self.out += [f"{'#' * level} `{title}` {{#{_anchor(path)}}}", "",
                     f"One of {len(models)} forms, chosen by `{key}`: "
                     + ", ".join(_toml(v) for v in values) + ".", ""]
        # variants with the same keys (e.g. the integrators of one group) share one table
        groups: dict = {}
        for model, value in zip(models, values):
            signature = tuple((n, repr(f.annotation), repr(f.default))
                              for n, f in model.model_fields.items() if n != key)
            groups.setdefault(signature, []).append((model, value))
        for members in groups.values():
            model = members[0][0]
            label = " or ".join(f"{key} = {_toml(v).strip('`')}" for _, v in members)
            sub = f"{path}.{key}={members[0][1]}"
            self.out += [f"{'#' * (level + 1)} `{title}` with `{label}` {{#{_anchor(sub)}}}",
                         ""]
            self.section_body(model, path, kind, level + 1, skip=key)

    def section_body(self, model, path, kind, level, skip):
        """A variant: its docstring and keys (the heading is the caller's)."""
        start = len(self.out)
        self.section(model, path, kind, level, first=skip)
        # drop the heading that section() wrote (the variant has its own)
        del self.out[start:start + 2]

    def pair_section(self, path, level):
        from dissipy.forces import declare
        from dissipy.forces.styles import STYLES

        self.out += [f"{'#' * level} `[[{path}.<style>]]` {{#{_anchor(path)}}}", "",
                     "One array of tables per pair style (`[[pair.soft]]`, `[[pair.lj]]`, "
                     "...); each entry sets the parameters of the type pairs of its `types`. "
                     "Registered styles: " + ", ".join(f"`{s}`" for s in STYLES) + ".", "",
                     declare.pair_styles_table(STYLES.values()), ""]


def page() -> str:
    """The Markdown of the input reference."""
    import dissipy
    from dissipy.config import schema

    model = schema.config_model()
    r = _Renderer()
    r.out += [
        "# Input reference", "",
        f"Every key an input file may hold, generated from the input schema of dissipy "
        f"{dissipy.__version__} (`dissipy.config.schema`) when this site was built, so it "
        "lists exactly what `dissipy run` and `dissipy validate` accept. The guide with "
        "examples and the cross-checks between sections is [Input files](../input.md); units "
        "are explained in [Units](../units.md).", "",
        "How to read the tables:", "",
        "* **Type**: a number is a TOML float or integer, an integer must be a TOML integer, a "
        "bool is `true` or `false` (never `1`); bounds are inclusive (≥, ≤) or strict (>, <). "
        "Unknown keys are errors.",
        "* **Default**: *required* keys must be given; *not set* means the key is optional and "
        "its absence has the meaning given in the last column.",
        "* **Units**: the dimension of the value, in the unit system of `units` (reduced: "
        "multiples of the reduced units; `real` and `metal`: the LAMMPS units of that "
        "dimension). Blank: a pure number, a name or a path.",
        "* A `[table]` key can be written as a TOML table (`[system.fill]`) or inline "
        "(`fill = { method = \"random\", density = 3.0 }`); `[[array]]` keys are arrays of "
        "tables, one entry per `[[...]]` block.", "",
    ]
    r.section(model, "", "table", 2)
    return "\n".join(r.out).rstrip() + "\n"


def on_files(files, config):
    from mkdocs.structure.files import File

    files.append(File.generated(config, PAGE, content=page()))
    return files


if __name__ == "__main__":
    print(page())
