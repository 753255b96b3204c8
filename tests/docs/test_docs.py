"""The documentation site: every public name in the API reference, every page link resolving,
every example in the gallery, and the strict build passing (issue 20).

The API and input-reference pages are generated at build time by the hooks in
``docs/hooks/``; the tests call those hooks directly (fast) and, where mkdocs is installed,
build the site once in a temporary folder and look for each name in the HTML.
"""

import importlib
import importlib.util
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

import dissipy

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
GALLERY = DOCS / "gallery"


def _load_hook(name):
    spec = importlib.util.spec_from_file_location(f"_docs_hook_{name}",
                                                  DOCS / "hooks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def api():
    return _load_hook("api_reference")


@pytest.fixture(scope="module")
def generated_pages(api):
    """Path under docs/ -> Markdown of every page the hooks generate."""
    pages = dict(api.pages())
    pages[_load_hook("input_reference").PAGE] = _load_hook("input_reference").page()
    return pages


# ------------------------------------------------------------------------ (a) API reference
def _subpackages():
    return [n for n in dissipy.__all__ if (ROOT / "src" / "dissipy" / n).is_dir()]


def test_every_subpackage_of_dissipy_all_has_an_api_page(api):
    documented = {name for name, _ in api.PACKAGES}
    assert set(_subpackages()) <= documented


def test_every_top_level_name_is_in_the_api_reference(api):
    page = api.pages()[f"{api.PAGE_DIR}/dissipy.md"]
    targets = api.top_level_targets()
    assert list(targets) == list(dissipy.__all__)
    for name in dissipy.__all__:
        if name in _subpackages():
            assert f"]({name}.md)" in page, name
        elif name == "__version__":
            assert "## `__version__`" in page
        else:
            # documented where it is defined and exported: the same object as dissipy.<name>
            module, attr = targets[name].rsplit(".", 1)
            assert getattr(importlib.import_module(module), attr) is getattr(dissipy, name)
            assert f"::: {targets[name]}\n" in page, name


@pytest.mark.parametrize("package", [name for name, _ in _load_hook("api_reference").PACKAGES])
def test_every_name_of_a_subpackage_all_is_in_the_api_reference(api, package):
    module = importlib.import_module(f"dissipy.{package}")
    page = api.pages()[f"{api.PAGE_DIR}/{package}.md"]
    assert api.public_names(package) == list(module.__all__)
    for name in module.__all__:
        assert f"::: dissipy.{package}.{name}\n" in page, f"dissipy.{package}.{name}"


@pytest.fixture(scope="session")
def built_site(tmp_path_factory):
    """The site, built once in strict mode (any warning fails it)."""
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings_handlers.python")
    site = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(site)], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return site


def test_the_built_api_reference_has_every_public_name(built_site, api):
    html = {p: (built_site / api.PAGE_DIR / p / "index.html").read_text(encoding="utf-8")
            for p in ["dissipy"] + [name for name, _ in api.PACKAGES]}
    missing = []
    for name, target in api.top_level_targets().items():
        if name in _subpackages() or name == "__version__":
            continue
        if f'id="{target}"' not in html["dissipy"]:
            missing.append(f"dissipy.{name}")
    for package, _ in api.PACKAGES:
        for name in importlib.import_module(f"dissipy.{package}").__all__:
            if f'id="dissipy.{package}.{name}"' not in html[package]:
                missing.append(f"dissipy.{package}.{name}")
    assert not missing, f"not rendered in the API reference: {missing}"


def test_the_built_input_reference_has_every_section(built_site):
    from dissipy.config import schema

    html = (built_site / "reference" / "input" / "index.html").read_text(encoding="utf-8")
    for key in schema.config_model().model_fields:
        assert f"<code>{key}</code>" in html, key


# ------------------------------------------------------------------------------ (b) links
_FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
_INLINE_CODE = re.compile(r"`+[^`\n]*`+")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def slugify(text: str) -> str:
    """The anchor MkDocs' ``toc`` extension gives a heading (Python-Markdown's slugify)."""
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def _heading_text(raw: str) -> str:
    raw = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", raw)   # a link: its text
    return raw.replace("`", "").strip()


def anchors(markdown: str) -> set:
    """Every anchor of a page: heading slugs (with ``_1``, ``_2`` for repeats) and explicit
    ``{#id}`` attributes."""
    out, seen = set(), {}
    for line in _FENCE.sub("", markdown).splitlines():
        match = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not match:
            continue
        text = match[1]
        explicit = re.search(r"\{\s*#([^\s}]+)[^}]*\}\s*$", text)
        if explicit:
            out.add(explicit[1])
            continue
        slug = slugify(_heading_text(text))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}_{n}")
    out |= set(re.findall(r'\bid="([^"]+)"', markdown))
    return out


def links(markdown: str) -> list:
    """The link targets of a page, code blocks and code spans left out."""
    text = _INLINE_CODE.sub("", _FENCE.sub("", markdown))
    return _LINK.findall(text)


def _pages():
    return sorted(DOCS.rglob("*.md")) + [ROOT / "README.md"]


def _broken_links(path: Path, text: str, generated: dict) -> list:
    """Relative links of ``path`` whose file or anchor does not exist."""
    broken = []
    for target in links(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("//"):
            continue                                   # https:, mailto:, ...
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        try:
            rel = dest.relative_to(DOCS).as_posix()
        except ValueError:
            rel = None
        content = generated.get(rel)
        if content is None:
            if not dest.is_file():
                broken.append(f"{target} (no file {dest})")
                continue
            if not anchor:
                continue
            if dest.suffix != ".md":
                broken.append(f"{target} (an anchor into a non-Markdown file)")
                continue
            content = dest.read_text(encoding="utf-8")
        if anchor and anchor not in anchors(content):
            broken.append(f"{target} (no heading '#{anchor}' in {dest.name})")
    return broken


@pytest.mark.parametrize("path", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_anchor_resolves(path, generated_pages):
    broken = _broken_links(path, path.read_text(encoding="utf-8"), generated_pages)
    assert not broken, f"{path.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_generated_pages_links_resolve(generated_pages):
    for rel, text in generated_pages.items():
        broken = _broken_links(DOCS / rel, text, generated_pages)
        assert not broken, f"{rel}: " + "; ".join(broken)


def test_the_link_checker_finds_a_broken_link_and_a_broken_anchor(generated_pages):
    page = DOCS / "index.md"
    text = "[ok](running.md) [file](no-such-page.md) [anchor](units.md#no-such-heading)"
    broken = _broken_links(page, text, generated_pages)
    assert len(broken) == 2 and "no-such-page.md" in broken[0] and "no-such-heading" in broken[1]
    assert slugify("What happens when ...") == "what-happens-when"
    assert slugify("`[system.state_law.<type>]` (DPDE)") == "systemstate_lawtype-dpde"


# ---------------------------------------------------------------------------- (c) gallery
def test_the_gallery_lists_every_example():
    page = (DOCS / "gallery.md").read_text(encoding="utf-8")
    headings = set(re.findall(r"^## `([^`]+)`", page, re.M))
    on_disk = {p.name for p in (ROOT / "examples").iterdir() if p.is_file()}
    assert on_disk <= headings, f"not in docs/gallery.md: {sorted(on_disk - headings)}"
    assert headings <= on_disk, f"in the gallery but not in examples/: {headings - on_disk}"


def test_the_gallery_pictures_exist_are_small_and_are_all_shown():
    page = (DOCS / "gallery.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"\]\(gallery/([^)]+\.png)\)", page))
    on_disk = {p.name for p in GALLERY.glob("*.png")}
    assert shown, "the gallery shows no picture"
    assert shown == on_disk, (f"shown but missing: {shown - on_disk}; "
                              f"not shown: {on_disk - shown}")
    for name in on_disk:
        assert (GALLERY / name).stat().st_size < 150_000, name
