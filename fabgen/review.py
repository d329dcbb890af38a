"""Preview images of written cut files, for a human to look at.

Renders the DXF as written (not the in-memory geometry) with ezdxf's drawing add-on on a
matplotlib Agg canvas, white background; ACI 7 (``CUT_OUTER``) shows black, ``CUT_INNER`` red,
``LABEL`` green, ``SHEET`` blue.
"""

from __future__ import annotations

import os


def render_dxf_png(dxf_path: str | os.PathLike, png_path: str | os.PathLike, *, dpi: int = 150,
                   max_size_in: float = 12.0) -> None:
    """Render the modelspace of ``dxf_path`` to a PNG at ``png_path``.

    dpi : image resolution [1/in]
    max_size_in : length of the longer image side [in]; the other side follows the drawing extents
    """
    import ezdxf
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ezdxf import bbox
    from ezdxf.addons.drawing import matplotlib as draw_mpl

    doc = ezdxf.readfile(os.fspath(dxf_path))
    msp = doc.modelspace()
    ext = bbox.extents(msp)
    w, h = (ext.size.x, ext.size.y) if ext.has_data else (1.0, 1.0)
    scale = max_size_in / max(w, h, 1e-9)
    size = (max(1.0, w * scale), max(1.0, h * scale))
    draw_mpl.qsave(msp, os.fspath(png_path), bg="#FFFFFF", dpi=dpi, size_inches=size)
