"""mkdocs hooks (mkdocs.yml `hooks:`): the campaign reports of `reports/` become pages of the site
under `reports/` (their figures beside them), kept where they are written, and a page may include
a section of a report by its heading.

A page includes one with a line

    <!-- include reports/pontani2023_mc.md#Table 3 layout: final values at touchdown -->

replaced by that section's text (to the next heading of its level or above; its own headings one
level down, its relative links pointed into reports/). A heading that is not there fails the build.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parent.parent
REPORTS = ROOT / "reports"
_INCLUDE = re.compile(r"^<!-- include (reports/[\w.-]+\.md)#(.+?) -->$", re.M)
_HEADING = re.compile(r"^(#+) (.*)$")


def on_files(files, config):
    for path in sorted(REPORTS.iterdir()):
        if path.suffix in (".md", ".png"):
            files.append(File.generated(config, f"reports/{path.name}", abs_src_path=str(path)))
    return files


def section(path: Path, heading: str) -> str:
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        m = _HEADING.match(line)
        if m and m.group(2).strip() == heading:
            level, body = len(m.group(1)), []
            for rest in lines[i + 1:]:
                h = _HEADING.match(rest)
                if h and len(h.group(1)) <= level:
                    break
                body.append(f"#{rest}" if h else rest)
            return "\n".join(body).strip("\n")
    raise PluginError(f"{path.name}: no heading {heading!r} to include")


def on_page_markdown(markdown, page, config, files):
    def include(m):
        text = section(ROOT / m.group(1), m.group(2).strip())
        return re.sub(r"\]\((?!https?:|#|/)([^)]+)\)", r"](reports/\1)", text)

    return _INCLUDE.sub(include, markdown)
