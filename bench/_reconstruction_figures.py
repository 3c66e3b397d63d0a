"""Pictures for the reconstruction benchmark: input, reconstruction and truth per category."""

from pathlib import Path

import numpy as np


def save_figures(rows, folder: Path) -> list[Path]:
    """One PNG per category from its first instance: a row per input mode, three panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for category in dict.fromkeys(r["category"] for r in rows):
        firsts = [r for r in rows if r["category"] == category and r["index"] == 0]
        fig = plt.figure(figsize=(9, 3.2 * len(firsts)))
        for row, r in enumerate(firsts):
            clouds = r["_clouds"]
            centre = clouds[2].mean(axis=0)
            span = np.ptp(clouds[2], axis=0).max() * 0.6
            titles = (f"input ({len(clouds[0])} pts, CD {r['cd_input_cm']:.2f} cm)",
                      f"reconstruction (CD {r['cd_cm']:.2f} cm)", "truth")
            for col, (pts, title) in enumerate(zip(clouds, titles)):
                ax = fig.add_subplot(len(firsts), 3, 3 * row + col + 1, projection="3d")
                p = pts - centre
                ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=1.5, c=p[:, 2], cmap="viridis")
                ax.set_xlim(-span, span)
                ax.set_ylim(-span, span)
                ax.set_zlim(-span, span)
                ax.view_init(elev=20, azim=-60)
                ax.set_axis_off()
                ax.set_title(f"{r['mode']}: {title}" if col == 0 else title, fontsize=8)
        fig.suptitle(f"{category} (held-out instance 0)", fontsize=10)
        fig.tight_layout()
        path = folder / f"reconstruction_{category}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written
