"""One self-contained HTML file: headings, text, tables, preformatted text and figures inline (base64 PNG).

Nothing is fetched when the page opens (no scripts, no stylesheets, no
images by reference), so the file can be mailed to a colleague as it is.
Used by the run report and the campaign report.

Example::

    doc = Document("Run bench_sof_15s")
    doc.heading("Metrics")
    doc.table(["simulation", "acc pk (m/s^2)"], [["nominal", "12.3"]], caption="one row per simulation")
    doc.figure(png_bytes, "Body acceleration")
    write_file("out/report.html", doc.html())
"""
from __future__ import annotations

import base64
import html
from pathlib import Path

from . import canvas
from .files import write_bytes

_CSS = """
body { font-family: Georgia, serif; max-width: 68em; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.8em; margin: 0.6em 0; }
th, td { border: 1px solid #bbb; padding: 0.15em 0.45em; text-align: left; }
th { background: #eee; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
caption { caption-side: bottom; text-align: left; font-size: 0.9em; color: #555; padding-top: 0.3em; }
figure { margin: 1em 0; } figure img { max-width: 100%; }
figcaption { font-size: 0.9em; color: #555; }
pre { background: #f6f6f6; padding: 0.6em; font-size: 0.8em; overflow-x: auto; }
.note { color: #555; font-size: 0.9em; }
"""


def png_bytes(fig, dpi: int = 110, house: bool = True) -> bytes:
    """The PNG of a matplotlib figure, saved within the style it was made in (:func:`.canvas.style`)."""
    return canvas.saved(fig, "png", dpi, house)


class Document:
    """An HTML page built block by block; :meth:`html` is the whole file."""

    def __init__(self, title: str):
        self.title = title
        self.blocks: list[str] = []

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def paragraph(self, text: str, note: bool = False) -> None:
        cls = ' class="note"' if note else ""
        self.blocks.append(f"<p{cls}>{html.escape(text)}</p>")

    def items(self, lines: list[str]) -> None:
        self.blocks.append("<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in lines) + "</ul>")

    def pre(self, text: str) -> None:
        self.blocks.append(f"<pre>{html.escape(text)}</pre>")

    def table(self, headers: list[str], rows: list[list], caption: str = "", name: str = "") -> None:
        """A table; ``name`` (``data-name``) lets a reader or a test find it."""
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
        body = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in rows)
        cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
        attr = f' data-name="{html.escape(name)}"' if name else ""
        self.blocks.append(f"<table{attr}>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")

    def figure(self, png: bytes, caption: str, name: str = "") -> None:
        data = base64.b64encode(png).decode("ascii")
        alt = html.escape(caption)
        attr = f' data-name="{html.escape(name)}"' if name else ""
        self.blocks.append(f'<figure{attr}><img alt="{alt}" src="data:image/png;base64,{data}">'
                           f"<figcaption>{alt}</figcaption></figure>")

    def html(self) -> str:
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
                f"<h1>{html.escape(self.title)}</h1>\n" + "\n".join(self.blocks) + "\n</body></html>\n")


def _cell(c) -> str:
    text = str(c)
    try:
        float(text)
        return f'<td class="n">{html.escape(text)}</td>'
    except ValueError:
        return f"<td>{html.escape(text)}</td>"


def write_file(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`suspension_sim.files.write_bytes`: a temporary file in the
    same folder, fsynced, then renamed); a full disk or a read-only folder is one line, the previous file kept."""
    return write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)
