"""How the MuJoCo plant draws its boom: the points of a frame, for the recordings' 3-D view.

:class:`BoomDrawing` is the part of :class:`~mjflex.plants.mujoco_plant.MujocoPlant` that says
where a frame's points are read (:class:`~mjflex.plants.observe.FrameViews`, which the
compiled tick loop reads too) and draws one now (``boom_geometry``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjflex import names
from mjflex.plants.observe import ANCHOR, BODY, CHAIN, SITE, FrameViews, draw_frame

__all__ = ["BoomDrawing"]


class BoomDrawing:
    """The boom's frames (module docstring); it reads the plant's ``model``, ``data``,
    ``kind``, ``views``, ``params`` and ``cylinder_specs``."""

    def frame_views(self) -> FrameViews:
        """Where the boom's frames are read (:class:`~mjflex.plants.tick_loop.FrameViews`): the
        single boom's pivot, hinges and tip; a model's every body origin in tree order, then the
        tip; the first cylinder's pin and base (a tendon's last and first site; a slide joint:
        its body and its anchor)."""
        m, d = self.model, self.data
        if self.kind == CHAIN:
            links = self.params.boom.links
            line = ([m.body(names.ROOT_BODY).id]
                    + [m.body(names.segment_body(i)).id for i in range(1, links + 1)]
                    + [m.body(names.PAYLOAD_BODY).id])
            kinds = [BODY] * len(line)
            pin = (SITE, m.site(names.CYL_PIN_SITE).id)
            base = (SITE, m.site(names.CYL_BASE_SITE).id)
        else:
            v = self.views
            line, kinds = list(range(1, m.nbody)), [BODY] * (m.nbody - 1)
            line.append(v.tip_site if v.tip_site >= 0 else v.tip_body)
            kinds.append(SITE if v.tip_site >= 0 else BODY)
            spec = self.cylinder_specs[0]
            pin = base = (-1, 0)
            if spec.transmission == "tendon":
                t = m.tendon(spec.target).id
                adr, num = m.tendon_adr[t], m.tendon_num[t]
                if all(int(m.wrap_type[adr + k]) == int(mujoco.mjtWrap.mjWRAP_SITE)
                       for k in (0, num - 1)):
                    pin = (SITE, int(m.wrap_objid[adr + num - 1]))
                    base = (SITE, int(m.wrap_objid[adr]))
            else:
                j = m.joint(spec.target).id
                pin, base = (BODY, int(m.jnt_bodyid[j])), (ANCHOR, j)
        return FrameViews(d.site_xpos, d.xpos, d.xanchor, np.array(kinds, dtype=np.int64),
                          np.array(line, dtype=np.int64), pin[0], pin[1], base[0], base[1])

    def boom_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For drawing, in world coordinates: the boom's centre line (K, 3), the first
        cylinder's pin and base (3,) each (:meth:`frame_views`)."""
        f = self.frame_views()
        boom, pin, base = np.zeros((f.line_id.size, 3)), np.zeros(3), np.zeros(3)
        draw_frame(f, boom, pin, base)
        return boom, pin, base

