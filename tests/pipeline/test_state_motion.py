"""Cross-frame state under camera motion: the stored logits and where they may be hot."""

import numpy as np

from pipeline.state import PipelineState
from pipeline.thermal import mask_from_logits


def _state_with_hot_block(shape=(120, 160)):
    st = PipelineState()
    st.logits = np.full(shape, 40, np.uint8)
    st.logits[30:50, 60:90] = 230  # hot pixels, rows 30–49, columns 60–89
    st.hot_roi = (55, 25, 95, 55)
    st.world_to_pixel = np.eye(3)
    return st


def _translation(dx, dy):
    return np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])


def test_the_hot_window_follows_the_warped_logits():
    st = _state_with_hot_block()
    st.move_to(_translation(12.0, -7.0), (120, 160))
    ys, xs = np.nonzero(mask_from_logits(st.logits))
    x0, y0, x1, y1 = st.hot_roi
    # every hot pixel (bar the neutral border the warp uncovers) lies in the window
    inner = (xs >= 12) & (ys < 113)
    assert (xs[inner] >= x0).all() and (xs[inner] < x1).all()
    assert (ys[inner] >= y0).all() and (ys[inner] < y1).all()
    # and the window moved with the image rather than growing to the whole frame
    assert (x0, y0) == (55 + 12 - 2, 25 - 7 - 2)
    assert (x1 - x0, y1 - y0) == (40 + 4, 30 + 4)


def test_a_window_moved_out_of_the_frame_is_gone_and_none_stays_none():
    st = _state_with_hot_block()
    st.move_to(_translation(400.0, 0.0), (120, 160))
    assert st.hot_roi is None
    st = _state_with_hot_block()
    st.hot_roi = None
    st.move_to(_translation(3.0, 3.0), (120, 160))
    assert st.hot_roi is None
