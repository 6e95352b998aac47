"""report.md -> report.html beside it (`--html`): one self-contained page per report, the
figures linked by the same relative paths as in the markdown, so the folder can be moved,
zipped or served as it is.

Markdown is converted by Python-Markdown (`markdown`, pinned in requirements.txt) with its
`tables` and `fenced_code` extensions: the subset the reports emit (headings, paragraphs,
lists, pipe tables, code, images).
"""

import html
from pathlib import Path

from ..errors import BadInput

STYLE = """body{font-family:system-ui,sans-serif;max-width:70em;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0}
th,td{border:1px solid #bbb;padding:.25em .6em;text-align:left}th{background:#f0f0f0}
img{max-width:100%;height:auto}code{background:#f4f4f4;padding:0 .2em}
pre{background:#f4f4f4;padding:.6em;overflow-x:auto}"""


def markdown_to_html(text: str, title: str) -> str:
    try:
        import markdown
    except ImportError:
        raise BadInput("--html: needs the Python package 'markdown' (pip install "
                       "markdown==3.11.3; on a ROS 2 install: rosdep key python3-markdown)"
                       ) from None
    body = markdown.markdown(text, extensions=["tables", "fenced_code"], output_format="html")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            f"{body}\n</body>\n</html>\n")


def write_html(md_path) -> Path:
    """Write <name>.html beside <name>.md; returns its path."""
    md_path = Path(md_path)
    text = md_path.read_text(encoding="utf-8")
    first = next((line.lstrip("# ").strip() for line in text.splitlines()
                  if line.startswith("#")), md_path.stem)
    out = md_path.with_suffix(".html")
    out.write_text(markdown_to_html(text, first), encoding="utf-8")
    return out


def markdown_reports(summary) -> list:
    """Every report .md a command's JSON summary names (a path to a .md file, or a directory
    holding report.md), each once, in order."""
    found = []

    def walk(v):
        if isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, (list, tuple)):
            for x in v:
                walk(x)
        elif isinstance(v, str) and v:
            p = Path(v)
            if p.suffix == ".md" and p.is_file():
                found.append(p)
            elif p.is_dir() and (p / "report.md").is_file():
                found.append(p / "report.md")

    walk(summary)
    out = []
    for p in found:
        if p.resolve() not in {q.resolve() for q in out}:
            out.append(p)
    return out
