"""Matplotlib figures without pyplot: the caller's matplotlib session is left as it was.

The reports, the campaign plots and the Youla comparison draw on
:class:`matplotlib.figure.Figure` objects with an Agg canvas of their own,
and apply the house style with :func:`matplotlib.rc_context` while they
create, lay out and save a figure.  So a library user (a notebook, a script
with its own figures) keeps their backend (no ``matplotlib.use``), their
``rcParams`` and their open figures (nothing is registered with pyplot, so
nothing needs ``plt.close``, and a figure is freed when it is no longer
referenced).
"""
from __future__ import annotations

import contextlib
import functools
import io

STYLE = {"font.family": "serif", "font.size": 8.5, "axes.grid": True, "grid.alpha": 0.35,
         "axes.spines.top": False, "axes.spines.right": False, "lines.linewidth": 0.8,
         "legend.fontsize": 7, "figure.dpi": 110, "axes.titlesize": 8.5}


def style(house: bool = True) -> contextlib.AbstractContextManager:
    """The style for creating, laying out and saving a figure: matplotlib's defaults with :data:`STYLE`, or
    the defaults alone (``house=False``: the campaign plots, the Youla figures); never the caller's rcParams,
    so that a figure looks the same whoever draws it."""
    import matplotlib.style
    return matplotlib.style.context(["default", STYLE] if house else "default")


def styled(draw):
    """``draw`` (a function that makes or lays out a figure) run within :func:`style`."""
    @functools.wraps(draw)
    def within(*args, **kwargs):   # a pass-through: ``draw`` checks its own arguments
        with style():
            return draw(*args, **kwargs)
    return within


def figure(figsize: tuple[float, float]):
    """A new figure of ``figsize`` inches on an Agg canvas (create it within :func:`style`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def subplots(rows: int, cols: int, figsize: tuple[float, float], **options):
    """``(figure, axes)`` as ``pyplot.subplots`` gives them, on a figure of :func:`figure`.

    ``options`` are :meth:`matplotlib.figure.Figure.subplots`' own keywords (``squeeze``, ``sharex``, ...),
    checked by it."""
    fig = figure(figsize)
    return fig, fig.subplots(rows, cols, **options)


def colours(name: str) -> tuple:
    """The colours of a qualitative colormap (``"tab10"``, ``"tab20"``)."""
    import matplotlib
    return matplotlib.colormaps[name].colors


def saved(fig, image_format: str = "png", dpi: float | None = None, house: bool = True) -> bytes:
    """The bytes of ``fig`` saved as ``image_format``, within the style it was made in."""
    buf = io.BytesIO()
    with style(house):
        fig.savefig(buf, format=image_format, **({} if dpi is None else {"dpi": dpi}))
    return buf.getvalue()
