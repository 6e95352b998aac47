"""Reports as artefacts: every report .md links its figures by relative paths that exist, and
`--html` writes a page beside it with the same tables and figures."""

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from bushing_ros.paths import default_params
from bushing_ros.report.html import markdown_reports, markdown_to_html, write_html

MD = """# Data sheet: dynamic stiffness

Model: `x.yaml`. Values ± one standard uncertainty.

- first
- second

![the figure](fig.png)

| f (Hz) | \\|K*\\| (N/mm) | in range |
|---|---|---|
| 0.1 | 2.26 ± 0.0094 | ✓ |
| 10 | 2.33 ± 0.017 | ✗ |

```
code <kept> & escaped
```
"""


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.imgs, self.rows, self.cells, self.title = [], [], [], None, ""
        self._in_title = False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.imgs.append(dict(attrs))
        elif tag == "tr":
            self.cells = []
            self.rows.append(self.cells)
        elif tag == "title":
            self._in_title = True

    def handle_endtag(self, tag):
        if tag == "title":
            self._in_title = False

    def handle_data(self, data):
        if self._in_title:
            self.title += data
        elif self.cells is not None and self.tags and self.tags[-1] in ("td", "th") \
                and data.strip():
            self.cells.append(data.strip())


def parse(text):
    page = Page()
    page.feed(text)
    return page


def test_markdown_subset_to_html():
    text = markdown_to_html(MD, "Data sheet")
    page = parse(text)
    assert text.startswith("<!DOCTYPE html>") and '<meta charset="utf-8">' in text
    assert page.title == "Data sheet"
    assert [t for t in ("h1", "ul", "li", "table", "pre", "code") if t not in page.tags] == []
    assert page.imgs == [{"alt": "the figure", "src": "fig.png"}]
    assert page.rows == [["f (Hz)", "|K*| (N/mm)", "in range"],
                         ["0.1", "2.26 ± 0.0094", "✓"], ["10", "2.33 ± 0.017", "✗"]]
    assert "code &lt;kept&gt; &amp; escaped" in text


def test_write_html_beside_the_markdown(tmp_path):
    md = tmp_path / "report.md"
    md.write_text(MD, encoding="utf-8")
    out = write_html(md)
    assert out == tmp_path / "report.html"
    assert parse(out.read_text(encoding="utf-8")).title == "Data sheet: dynamic stiffness"


def test_reports_named_in_a_summary_are_found_once(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "report.md").write_text("# a\n")
    (tmp_path / "b.md").write_text("# b\n")
    summary = {"report": str(tmp_path / "a"), "x": {"md": str(tmp_path / "a" / "report.md")},
               "files": [str(tmp_path / "b.md"), str(tmp_path / "missing.md")], "n": 3}
    assert markdown_reports(summary) == [tmp_path / "a" / "report.md", tmp_path / "b.md"]


def _image_links(md_path):
    return re.findall(r"!\[[^\]]*\]\(([^)]+)\)", Path(md_path).read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def sine_log(tmp_path_factory):
    from conftest import ProcessGroup

    tmp = tmp_path_factory.mktemp("html")
    prog = tmp / "p.yaml"
    prog.write_text("name: h\nsample_rate: 50 Hz\nrest: 20 s\ntests:\n"
                    "  - {id: s, kind: sine, amplitude: 1 mm, frequency: [0.5 Hz, 2 Hz], "
                    "cycles: 6}\n"
                    "  - {id: r, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold: 20 s}\n")
    group = ProcessGroup()
    try:
        proc = group.python("bushing_ros", "simulate", "--program", str(prog), "-o",
                            str(tmp / "log.mcap"))
        _, err = proc.communicate(timeout=120)
    finally:
        group.close()
    assert proc.returncode == 0, err
    return tmp / "log.mcap"


@pytest.mark.parametrize("command", [
    ["dynamic", "{log}", "--params", "{params}", "--report", "{out}/dyn", "--datasheet",
     "{out}/sheet", "--frequencies", "0.5,2", "--amplitudes", "1", "--preloads", "0"],
    ["report", "{log}", "-o", "{out}/test_report"],
])
def test_html_flag_writes_pages_whose_figures_resolve(processes, sine_log, tmp_path, command):
    args = [a.format(log=sine_log, params=default_params(), out=tmp_path) for a in command]
    proc = processes.python("bushing_ros", *args, "--html", "--json")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    mds = markdown_reports(summary)
    assert mds and len(summary["html"]) == len(mds)
    for md, page in zip(mds, summary["html"]):
        assert Path(page) == md.with_suffix(".html")
        links = _image_links(md)
        assert links, md
        for link in links:                       # relative, and there beside the file
            assert not Path(link).is_absolute() and "://" not in link
            assert (md.parent / link).is_file(), link
        srcs = [img["src"] for img in parse(Path(page).read_text(encoding="utf-8")).imgs]
        assert srcs == links


def test_html_without_a_report_says_so(processes, sine_log, tmp_path):
    proc = processes.python("bushing_ros", "dynamic", str(sine_log), "--html")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "--html: no report was written" in err
