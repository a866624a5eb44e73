"""Batched ray casting against a box whose every crossing is known."""

import numpy as np
from manifold3d import Manifold

from fabgen.geometry.measure import free_distances_mm, inside, ray_hits, walls_along_mm


def box_mesh():
    solid = Manifold.cube((10.0, 4.0, 6.0)).translate((0.0, -2.0, -3.0)) - \
        Manifold.cube((2.0, 2.0, 2.0)).translate((4.0, -1.0, -1.0))  # a closed cavity in the middle
    mesh = solid.to_mesh()
    return np.asarray(mesh.vert_properties, dtype=float)[:, :3], np.asarray(mesh.tri_verts, dtype=np.int64)


def test_batched_rays_cross_the_box_and_its_cavity_where_they_should():
    v, f = box_mesh()
    origins = np.array([[-1.0, 0.0, 0.0], [5.0, 0.0, 0.0], [5.0, 0.0, 0.0], [11.0, 0.0, 0.0]])
    directions = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    hits = ray_hits(v, f, origins, directions)
    assert np.allclose(hits[0], [1.0, 5.0, 7.0, 11.0])  # in, cavity, out of cavity, out
    assert np.allclose(hits[1], [1.0, 2.0])
    assert np.allclose(hits[2], [1.0, 3.0])
    assert hits[3].size == 0
    assert np.allclose(walls_along_mm(v, f, origins[1:3], directions[1:3]), [1.0, 2.0])
    assert np.allclose(free_distances_mm(v, f, origins[[0, 3]], directions[[0, 3]]), [1.0, np.inf])
    assert inside(v, f, [(0.5, 0.0, 0.0), (5.0, 0.0, 0.0), (20.0, 0.0, 0.0)]).tolist() == [True, False, False]
    single = [ray_hits(v, f, o, d)[0] for o, d in zip(origins, directions)]
    assert all(np.array_equal(a, b) for a, b in zip(single, hits))
