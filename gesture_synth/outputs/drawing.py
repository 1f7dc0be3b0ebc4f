# Copyright 2026 gesture_synth maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The avatar drawn in one frame: front and side views posed by URDF forward kinematics.

Frames are drawn directly with PIL (solid colours, no anti-aliasing, so a pixel's colour says
which body part covers it). Views (REP 103: x forward, y left, z up): *front* looks at the
avatar from ahead, so its left arm is on the image's right; *side* looks from the avatar's
right, forward pointing right. Under the columns run each track's gesture class and the
speech's pitch and intensity contours with a cursor. :mod:`gesture_synth.outputs.video` turns the
frames into a video with the speech.
"""

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import forward_kinematics
from gesture_synth.timing import HOP_S
from gesture_synth.motion.trajectory import Trajectory

#: RGB of each body part; left and right arm differ so that a viewer can tell them apart.
COLOURS = {'background': (250, 250, 247), 'panel': (236, 236, 232), 'body': (118, 128, 146),
           'head': (222, 184, 153), 'left': (214, 69, 35), 'right': (31, 109, 201),
           'text': (30, 30, 30), 'f0': (122, 40, 160), 'intensity': (60, 150, 80),
           'cursor': (0, 0, 0)}
#: Fill colours of gesture-class bands in the contour strip (cycled).
CLASS_COLOURS = [(141, 211, 199), (255, 237, 111), (190, 186, 218), (251, 128, 114),
                 (128, 177, 211), (253, 180, 98), (179, 222, 105), (252, 205, 229)]
#: World window every panel shows [m]: horizontal half-width and vertical range (z).
VIEW_HALF_WIDTH = 1.0
VIEW_Z = (-0.40, 1.25)
#: Arm points drawn, from the shoulder out: (link, offset in the link frame [m]).
ARM_POINTS = (('{side}_shoulder', (0, 0, 0)), ('{side}_elbow_link', (0, 0, 0)),
              ('{side}_hand', (0, 0, 0)), ('{side}_hand', (0, 0, -0.18)))
#: Widths of the arm segments as fractions of the panel scale (upper arm, forearm, hand).
ARM_WIDTHS = (0.075, 0.06, 0.05)
#: Seconds of speech one page of the contour strip shows.
PAGE_S = 10.0
_VIEWS = ('front', 'side')


# -- geometry -----------------------------------------------------------------------------
@dataclass
class Layout:
    """Where everything goes in a frame of ``size = (width, height)`` pixels."""

    size: tuple
    n_tracks: int

    def __post_init__(self):
        w, h = self.size
        self.title_h = max(14, h // 24)
        self.class_h = max(14, h // 24)
        self.strip_h = max(40, h // 5)
        self.col_w = w // self.n_tracks
        self.panel_w = self.col_w // 2
        self.panel_h = h - self.title_h - self.class_h - self.strip_h
        self.scale = min(self.panel_w / (2.0 * VIEW_HALF_WIDTH),
                         self.panel_h / (1.05 * (VIEW_Z[1] - VIEW_Z[0])))
        self.font_px = max(9, min(self.title_h, self.class_h) - 4)

    def panel_box(self, track: int, view: str) -> tuple:
        """Return ``(x0, y0, x1, y1)`` of one panel [px]."""
        x0 = track * self.col_w + _VIEWS.index(view) * self.panel_w
        return x0, self.title_h, x0 + self.panel_w, self.title_h + self.panel_h

    def strip_box(self) -> tuple:
        """Return ``(x0, y0, x1, y1)`` of the contour strip [px]."""
        w, h = self.size
        return 0, h - self.strip_h, w, h

    def project(self, track: int, view: str, points) -> np.ndarray:
        """Project points in the avatar's root frame to pixels.

        Parameters
        ----------
        points : array_like [shape=(..., 3), m]

        Returns
        -------
        np.ndarray [shape=(..., 2), px]
            Column (x) and row (y) in the frame, float.
        """
        p = np.asarray(points, dtype=float)
        horizontal = p[..., 1] if view == 'front' else p[..., 0]
        x0, y0, x1, y1 = self.panel_box(track, view)
        zc = 0.5 * (VIEW_Z[0] + VIEW_Z[1])
        u = 0.5 * (x0 + x1) + self.scale * horizontal
        v = 0.5 * (y0 + y1) - self.scale * (p[..., 2] - zc)
        return np.stack([u, v], axis=-1)

    def depth(self, view: str, points) -> np.ndarray:
        """Distance towards the camera of each point (larger is nearer) [m]."""
        p = np.asarray(points, dtype=float)
        return p[..., 0] if view == 'front' else -p[..., 1]


def arm_points(model, joint_positions: np.ndarray) -> dict:
    """Return the drawn points of both arms for T configurations.

    Parameters
    ----------
    model : KinematicModel
        The avatar URDF (links ``{left,right}_shoulder``, ``_elbow_link``, ``_hand``).
    joint_positions : np.ndarray [shape=(T, len(model.joint_names)), rad]

    Returns
    -------
    dict
        ``{'left': (T, 4, 3), 'right': (T, 4, 3)}``: shoulder, elbow, wrist, hand tip [m].
    """
    poses = forward_kinematics(model, np.atleast_2d(joint_positions))
    out = {}
    for side in ('left', 'right'):
        pts = []
        for link, offset in ARM_POINTS:
            pose = poses[link.format(side=side)]
            pts.append(pose[:, :3, :3] @ np.asarray(offset, dtype=float) + pose[:, :3, 3])
        out[side] = np.stack(pts, axis=1)
    return out


def _body(model) -> dict:
    """Return the static torso box corners, neck and head centre/radius (root frame) [m]."""
    poses = forward_kinematics(model, np.zeros(len(model.joint_names)))
    torso = poses['torso']
    corners = np.array([[sx * 0.10, sy * 0.17, z] for sx in (-1, 1) for sy in (-1, 1)
                        for z in (0.0, 0.5)])
    head = poses['head'][:3, 3] + poses['head'][:3, :3] @ np.array([0, 0, 0.10])
    return {'torso': corners @ torso[:3, :3].T + torso[:3, 3],
            'neck': np.stack([poses['neck'][:3, 3], poses['head'][:3, 3]]),
            'head': head, 'head_r': 0.105,
            'shoulders': np.stack([poses['left_shoulder'][:3, 3],
                                   poses['right_shoulder'][:3, 3]])}


def check_avatar(model) -> None:
    """Raise ParameterError unless the URDF has the links that the renderer draws."""
    needed = {'torso', 'neck', 'head'} | {link.format(side=s) for link, _ in ARM_POINTS
                                          for s in ('left', 'right')}
    missing = sorted(needed - set(model.links))
    if missing:
        raise ParameterError(f'The URDF {model.name!r} lacks the links {missing} that the '
                             'avatar drawing needs; use urdf/avatar.urdf.')


def joint_matrix(model, traj: Trajectory, times: np.ndarray) -> np.ndarray:
    """Sample a trajectory at times [s] as a (T, n_urdf_joints) matrix [rad] (others at 0)."""
    names = model.joint_names
    unknown = sorted(set(traj.joint_names) - set(names))
    if unknown:
        raise ParameterError(f'The trajectory has joints {unknown} that the URDF '
                             f'{model.name!r} does not move ({names}); retarget it first '
                             '(gesture_synth.robot.retarget.Retargeter).')
    q = np.zeros((len(times), len(names)))
    if len(traj):
        sampled = traj.sample(times)
        for j, name in enumerate(traj.joint_names):
            q[:, names.index(name)] = sampled[:, j]
    return q


# -- drawing ------------------------------------------------------------------------------
def _font(px: int):
    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


class FrameRasterizer:
    """Draws the frames of one video: a static background once, the arms and cursor per frame.

    Parameters
    ----------
    model : KinematicModel
        The avatar.
    titles : list of str
        One per track (column).
    size : (int, int)
        Frame width and height [px].
    duration_s : float
        Length of the performance [s] (pages of the contour strip).
    prosody : ProsodyFrames, optional
        Pitch and intensity to plot (nothing plotted when None).
    class_track : list of (class, start_frame, n_frames), optional
        Decoded gesture segments on the 25 ms grid, drawn as coloured bands.
    class_names : list of str, optional
        Names of the class indices.
    """

    def __init__(self, model, titles, size, duration_s, *, prosody=None, class_track=None,
                 class_names=None):
        check_avatar(model)
        self.model, self.titles = model, list(titles)
        self.layout = Layout(tuple(int(s) for s in size), len(self.titles))
        self.duration_s = float(duration_s)
        self.prosody, self.class_track = prosody, list(class_track or [])
        self.class_names = list(class_names or [])
        self.font = _font(self.layout.font_px)
        self.body = _body(model)
        self.page_s = min(PAGE_S, max(self.duration_s, 1e-3))
        self._page, self._background = None, None

    def class_name(self, label: int) -> str:
        """Return the display name of a class index (-1: none)."""
        if label < 0:
            return '-'
        if label < len(self.class_names):
            return str(self.class_names[label])
        return f'class {label}'

    def draw(self, t_s: float, arms: list, labels=None) -> np.ndarray:
        """Draw the frame at time t_s.

        Parameters
        ----------
        t_s : float
            Time of the frame [s].
        arms : list of dict
            Per track, ``{'left': (4, 3), 'right': (4, 3)}`` arm points (:func:`arm_points`
            at one time) [m].
        labels : list of int, optional
            Per track, the gesture class at t_s (-1 unknown).

        Returns
        -------
        np.ndarray [shape=(height, width, 3), uint8]
        """
        img = self._background_for(t_s).copy()
        draw = ImageDraw.Draw(img)
        lay = self.layout
        for k, pts in enumerate(arms):
            for view in _VIEWS:
                self._draw_arms(draw, k, view, pts)
            label = -1 if labels is None else int(labels[k])
            x0 = k * lay.col_w + 4
            y0 = lay.title_h + lay.panel_h + 1
            draw.text((x0, y0), 'gesture: ' + self.class_name(label), fill=COLOURS['text'],
                      font=self.font)
        self._draw_cursor(draw, t_s)
        return np.asarray(img)

    def _draw_arms(self, draw, track: int, view: str, pts: dict) -> None:
        lay = self.layout
        order = sorted(('left', 'right'), key=lambda s: lay.depth(view, pts[s]).mean())
        for side in order:  # far arm first
            px = lay.project(track, view, pts[side])
            colour = COLOURS[side]
            for i, frac in enumerate(ARM_WIDTHS):
                width = max(2, int(round(frac * lay.scale)))
                draw.line([tuple(px[i]), tuple(px[i + 1])], fill=colour, width=width)
                r = width / 2.0
                x, y = px[i + 1]
                draw.ellipse([x - r, y - r, x + r, y + r], fill=colour)
            r = max(2.0, 0.045 * lay.scale)
            x, y = px[3]
            draw.ellipse([x - r, y - r, x + r, y + r], fill=colour)

    def _background_for(self, t_s: float) -> Image.Image:
        page = int(max(t_s, 0.0) // self.page_s)
        if page != self._page:
            self._page, self._background = page, self._make_background(page)
        return self._background

    def _make_background(self, page: int) -> Image.Image:
        lay = self.layout
        img = Image.new('RGB', lay.size, COLOURS['background'])
        draw = ImageDraw.Draw(img)
        for k, title in enumerate(self.titles):
            draw.text((k * lay.col_w + 4, 1), title, fill=COLOURS['text'], font=self.font)
            for view in _VIEWS:
                x0, y0, x1, y1 = lay.panel_box(k, view)
                draw.rectangle([x0 + 1, y0, x1 - 2, y1 - 1], fill=COLOURS['panel'])
                draw.text((x0 + 4, y0 + 2), view, fill=COLOURS['body'], font=self.font)
                self._draw_body(draw, k, view)
        self._draw_strip(draw, page)
        return img

    def _draw_body(self, draw, track: int, view: str) -> None:
        lay, body = self.layout, self.body
        box = lay.project(track, view, body['torso'])
        draw.rectangle([box[:, 0].min(), box[:, 1].min(), box[:, 0].max(), box[:, 1].max()],
                       fill=COLOURS['body'])
        sh = lay.project(track, view, body['shoulders'])
        draw.line([tuple(sh[0]), tuple(sh[1])], fill=COLOURS['body'],
                  width=max(2, int(0.09 * lay.scale)))
        neck = lay.project(track, view, body['neck'])
        draw.line([tuple(neck[0]), tuple(neck[1])], fill=COLOURS['head'],
                  width=max(2, int(0.09 * lay.scale)))
        x, y = lay.project(track, view, body['head'])
        r = body['head_r'] * lay.scale
        draw.ellipse([x - r, y - r, x + r, y + r], fill=COLOURS['head'])

    def _strip_x(self, t_s, page: int):
        x0, _, x1, _ = self.layout.strip_box()
        return x0 + 4 + (np.asarray(t_s) - page * self.page_s) / self.page_s * (x1 - x0 - 8)

    def _draw_strip(self, draw, page: int) -> None:
        x0, y0, x1, y1 = self.layout.strip_box()
        t0, t1 = page * self.page_s, (page + 1) * self.page_s
        band_h = max(4, (y1 - y0) // 8)
        for cls, start, n in self.class_track:
            s, e = max(start * HOP_S, t0), min((start + n) * HOP_S, t1)
            if e > s:
                draw.rectangle([self._strip_x(s, page), y0 + 2, self._strip_x(e, page),
                                y0 + 2 + band_h], fill=CLASS_COLOURS[int(cls) % 8])
                draw.text((self._strip_x(s, page) + 2, y0 + 2 + band_h),
                          self.class_name(int(cls)), fill=COLOURS['text'], font=self.font)
        if self.prosody is None or not len(self.prosody):
            return
        t = np.asarray(self.prosody.time_s)
        sel = (t >= t0) & (t <= t1)
        top, bottom = y0 + 2 * band_h + self.layout.font_px, y1 - 3
        for key, values in (('intensity', np.asarray(self.prosody.intensity, dtype=float)),
                            ('f0', np.asarray(self.prosody.f0_hz, dtype=float))):
            v = np.where(values > 0, values, np.nan) if key == 'f0' else values
            finite = v[np.isfinite(v)]
            lo, hi = (finite.min(), finite.max()) if len(finite) else (0.0, 1.0)
            y = bottom - (v[sel] - lo) / max(hi - lo, 1e-9) * (bottom - top)
            x = self._strip_x(t[sel], page)
            for run in _finite_runs(y):
                pts = list(zip(x[run], y[run]))
                if len(pts) > 1:
                    draw.line(pts, fill=COLOURS[key], width=2)
        fp = self.layout.font_px
        draw.text((x1 - 7 * fp, y1 - fp - 4), 'F0', fill=COLOURS['f0'], font=self.font)
        draw.text((x1 - 5 * fp, y1 - fp - 4), 'intensity', fill=COLOURS['intensity'],
                  font=self.font)

    def _draw_cursor(self, draw, t_s: float) -> None:
        x0, y0, x1, y1 = self.layout.strip_box()
        x = float(self._strip_x(t_s, self._page))
        draw.line([(x, y0), (x, y1)], fill=COLOURS['cursor'], width=2)


def _finite_runs(y: np.ndarray) -> list:
    """Return index arrays of the runs of finite values in y."""
    ok = np.isfinite(y)
    idx = np.flatnonzero(ok)
    if not len(idx):
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    return np.split(idx, breaks)


# -- the performance ------------------------------------------------------------------------
