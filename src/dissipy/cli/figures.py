"""Blank matplotlib figures on the Agg canvas (no pyplot, no display), shared by the plots."""

import math


def figure(nplots, ncols=3):
    """``(figure, axes)``: ``nplots`` panels in rows of ``ncols``."""
    # lazy: matplotlib takes ~0.5 s to import; only plotting needs it
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure  # lazy: as above

    ncols = min(ncols, nplots)
    nrows = math.ceil(nplots / ncols)
    fig = Figure(figsize=(4.0 * ncols, 2.8 * nrows), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(nrows, ncols, k + 1) for k in range(nplots)]
