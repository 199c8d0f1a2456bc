"""Examples the project was not developed on: crops of scikit-image's CC0 photographs.

Quality is judged on textures that are not in the repository; these five crops, taken at
fixed windows (chosen once to hold one texture each, never per method), are the ones the
benchmarks measure beside the bundled examples. Gray sources stay gray.
"""

from __future__ import annotations

import numpy as np

from mi_gabor.errors import MiGaborError

#: name -> (scikit-image ``data`` function, crop (row, col, height, width), what it is)
CROPS = {
    "brick": ("brick", (192, 192, 128, 128), "brick wall, mortar lines"),
    "grass": ("grass", (192, 192, 128, 128), "grass blades"),
    "gravel": ("gravel", (192, 192, 128, 128), "gravel stones"),
    "chelsea_fur": ("chelsea", (4, 214, 88, 88), "striped cat fur (forehead)"),
    "coffee_wood": ("coffee", (150, 484, 112, 112), "table wood grain"),
}


def unseen_example(name: str) -> np.ndarray:
    """One crop of :data:`CROPS`, float64 in [0, 1], shape (h, w) or (h, w, 3).

    Raises
    ------
    MiGaborError
        An unknown name.
    """
    if name not in CROPS:
        raise MiGaborError(f"unknown unseen example '{name}', choose one of "
                           f"{', '.join(CROPS)}.")
    from skimage import data

    source, (r, c, h, w), _ = CROPS[name]
    image = getattr(data, source)()
    return image[r:r + h, c:c + w].astype(np.float64) / 255.0
