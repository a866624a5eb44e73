"""Printable part geometry: shape records, manifold3d builders and mesh checks.

The only package that imports manifold3d. The shape records
(:mod:`fabgen.geometry.shapes`) do not: names are resolved lazily here, so
``from fabgen.geometry.shapes import LinkShape`` (the manifest's import) stays
cheap and loads no mesh kernel.
"""

from importlib import import_module

_HOME = {
    "Part": "mesh", "check_part": "mesh", "make_part": "mesh",
    "FlexureShape": "shapes", "LinkShape": "shapes", "channel_sides": "shapes",
    "link_channel_length_mm": "shapes", "tendon_route_mm": "shapes",
    "build_flexure": "parts", "build_link": "parts",
}

__all__ = sorted(_HOME)


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value
