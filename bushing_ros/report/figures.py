"""Small matplotlib helpers shared by the reports: Agg backend, one figure -> one PNG."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..files import save_figure  # noqa: E402

MAX_POINTS = 4000


def new_figure(title, xlabel, ylabel, size=(8, 5)):
    """(Figure, Axes) of `size` inches at 100 dpi with the title, axis labels and a light grid."""
    fig, ax = plt.subplots(figsize=size, dpi=100)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def thin(x, *ys, max_points=MAX_POINTS):
    """Every k-th point so that a long record plots fast (keeps the last point)."""
    n = len(x)
    if n <= max_points:
        return (x, *ys)
    idx = np.unique(np.concatenate((np.arange(0, n, int(np.ceil(n / max_points))), [n - 1])))
    return (np.asarray(x)[idx], *(np.asarray(y)[idx] for y in ys))


def save(fig, path):
    """The figure laid out tightly, written as PNG to `path` (files.save_figure: beside, then
    renamed) and closed; returns path."""
    fig.tight_layout()
    save_figure(fig, path, format="png")
    plt.close(fig)
    return path


def relaxation_overlay(path, title, measured, model, model_label):
    """Normalised hold relaxations, measured (solid) and a model's (dashed, same colour):
    `measured` and `model` are lists of (step m, t since the hold start s, F(t) / F(0))."""
    fig, ax = new_figure(title, "time since the hold started (s)",
                         "force / force at the hold start (F(t) / F(0))")
    for (a, t, y), (_a, tm, ym) in zip(measured, model):
        line, = ax.plot(t, y, lw=1.0, label=f"measured, step {a / 1e-3:g} mm")
        ax.plot(tm, ym, "--", lw=0.8, color=line.get_color(),
                label=f"{model_label}, step {a / 1e-3:g} mm")
    ax.legend(fontsize=7)
    return save(fig, path)


def heat_map(path, title, matrix, row_labels, col_labels, xlabel, ylabel, unit="%"):
    """A matrix of relative errors (rows x columns, NaN cells left blank) as a colour map with each
    value written in its cell; saved to `path`, returns path."""
    fig, ax = new_figure(title, xlabel, ylabel, size=(8, 4.5))
    ax.grid(False)
    m = np.ma.masked_invalid(np.asarray(matrix, dtype=float))
    im = ax.imshow(m, cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(col_labels)), col_labels)
    ax.set_yticks(range(len(row_labels)), row_labels)
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            if not np.ma.is_masked(m[i, j]):
                ax.text(j, i, f"{m[i, j]:.3g}", ha="center", va="center", color="w", fontsize=8)
    fig.colorbar(im, ax=ax, label=f"relative error ({unit})")
    return save(fig, path)
