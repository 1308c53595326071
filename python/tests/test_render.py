"""octasplat.render: the player's headless path (works on a CPU adapter, lavapipe)."""

from __future__ import annotations

import numpy as np
import pytest

import octasplat


def test_render_gives_an_rgba_array_of_the_model(baked_bunny):
    img = octasplat.render(baked_bunny, size=(160, 120), background=(255, 255, 255))
    assert img.shape == (120, 160, 4) and img.dtype == np.uint8
    covered = (img[:, :, :3] != 255).any(axis=2).mean()
    # The default view fits the whole bunny: a good part of the frame, not all of it.
    assert 0.1 < covered < 0.9, covered
    assert (img[0, 0, :3] == 255).all()


def test_the_camera_and_options_change_the_image(baked_bunny):
    with octasplat.open(baked_bunny) as f:
        lo, hi = np.array(f.bounds[0]), np.array(f.bounds[1])
    centre = (lo + hi) / 2
    far = octasplat.render(baked_bunny, size=(96, 96), eye=centre + [0, 0, 20 * (hi - lo).max()],
                           target=centre, up=[0, 1, 0], fov=30)
    near = octasplat.render(baked_bunny, size=(96, 96), eye=centre + [0, 0, 2 * (hi - lo).max()],
                            target=centre, up=[0, 1, 0], fov=30)
    cover = lambda im: (im[:, :, :3] != 255).any(axis=2).mean()  # noqa: E731
    assert cover(near) > 4 * cover(far) > 0
    normal = octasplat.render(baked_bunny, size=(96, 96), color="normal", level=0)
    assert not np.array_equal(normal, octasplat.render(baked_bunny, size=(96, 96), level=0))


def test_render_errors(baked_bunny, tmp_path):
    with pytest.raises(ValueError, match="color"):
        octasplat.render(baked_bunny, color="plaid")
    with pytest.raises(ValueError, match="size"):
        octasplat.render(baked_bunny, size=(0, 10))
    with pytest.raises(octasplat.RenderError, match="nope.osplat"):
        octasplat.render(tmp_path / "nope.osplat")
