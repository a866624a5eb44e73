"""Printable part geometry: shape records, manifold3d builders and mesh checks.

The only package that imports manifold3d.
"""

from fabgen.geometry.mesh import Part, check_part, make_part
from fabgen.geometry.parts import (FlexureShape, LinkShape, build_flexure, build_link,
                                   link_channel_length_mm, tendon_route_mm)

__all__ = ["FlexureShape", "LinkShape", "Part", "build_flexure", "build_link", "check_part", "link_channel_length_mm",
           "make_part", "tendon_route_mm"]
