"""Exporters: each format in its own module, turning meshes and records into bytes."""
