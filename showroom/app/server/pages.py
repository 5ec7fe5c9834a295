"""The showroom's pages (``/``, ``/room``, ``/dress``; docs/web.md), each made by Jinja2 from
its template in ``pages/`` and the parts they share there: ``page.html``, the one shell (head,
style sheet, the scripts every page loads), and ``physical.html``, a physical render job's size
and samples and the boxes that follow it (what ``static/physical.js`` and ``common.js``'s
``followJob`` fill).  The pages' scripts and style stay in ``static/``, served as they are."""

from __future__ import annotations

from pathlib import Path

import jinja2
from fastapi.responses import HTMLResponse

__all__ = ["PAGES_DIR", "page"]

PAGES_DIR = Path(__file__).resolve().parent / "pages"

_ENV = jinja2.Environment(loader=jinja2.FileSystemLoader(PAGES_DIR), autoescape=True,
                          undefined=jinja2.StrictUndefined, trim_blocks=True,
                          lstrip_blocks=True, keep_trailing_newline=True)


def page(name: str) -> HTMLResponse:
    """The page ``pages/NAME.html`` made whole, for the browser to ask again each time
    (``Cache-Control: no-cache``: a restarted server's page at once)."""
    html = _ENV.get_template(f"{name}.html").render()
    return HTMLResponse(html, headers={"Cache-Control": "no-cache"})
