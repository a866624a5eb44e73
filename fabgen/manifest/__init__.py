"""The manifest of one finger as frozen records, and its one conversion to and from JSON.

:class:`FingerManifest` is what ``fabgen build`` says it made: the design it
came from, per joint the designed stiffness (eq. 9 and its consistent form),
routing (Remark 3) and infill, the user's actuation next to the force the
finger needs (Remark 1), every part with its shape, the plates, the predicted
motion and how the stiffness was designed. Validation, the report and
``fabgen report`` read these records, never the JSON.

Arrays are nested tuples of floats (immutable, comparable with ``==``, and
what JSON holds); :func:`frozen` makes them from numpy arrays. A per-sample
value that does not exist (a joint that did not move) is ``None``, JSON null.

:func:`manifest_json` and :func:`read_manifest` are the only JSON conversion,
generic over the records: the type hints drive decoding. A part's ``shape`` is
tagged with ``"kind": "link" | "flexure"``, so it reads back as the right
record. Every problem with a manifest raises :class:`~fabgen.errors.ManifestError`
with one line naming the file and the field, e.g.
``sixth/manifest.json: parts[3].bounds_mm: missing``. A manifest of another
version is refused with a line that says to rebuild: :data:`MANIFEST_VERSION`
is bumped on every incompatible change.
"""

from fabgen.manifest.codec import (MANIFEST_VERSION, SHAPE_KINDS, manifest_json, read_manifest,
                                  record_fields, to_json)
from fabgen.manifest.records import (FRAME, ActuationRecord, AssemblyStep, BomItem, ChecksRecord,
                                    DesignMethodRecord, DesignRecord, EllipseRecord, ErrorMetrics,
                                    FingerManifest, FitRecord, FlexureShape, IKRecord, JointRecord,
                                    LengthTerm, LinkShape, Matrix4, MaterialRecord, MetricsRecord,
                                    PartRecord, PlateObject, PlateRecord, PlateRef, PlayRecord,
                                    PredictionRecord, RulerCheck, RulerPoint, StiffnessSpread,
                                    TendonRecord, ToleranceRecord, ToleranceSourceRecord, coupon_parts,
                                    frozen)
from fabgen.manifest.records import PlateModifier, PrinterRecord, TableProvenance  # issue 9: print fidelity

__all__ = ["ActuationRecord", "AssemblyStep", "BomItem", "ChecksRecord", "LengthTerm", "PlayRecord",
           "RulerCheck", "RulerPoint", "coupon_parts", "DesignMethodRecord", "DesignRecord", "EllipseRecord",
           "ErrorMetrics", "ToleranceRecord", "ToleranceSourceRecord",
           "FRAME", "FingerManifest", "FitRecord", "FlexureShape", "IKRecord", "JointRecord",
           "LinkShape", "MANIFEST_VERSION",
           "MaterialRecord", "Matrix4", "MetricsRecord", "PartRecord", "PlateObject", "PlateRecord",
           "PlateRef", "PredictionRecord", "SHAPE_KINDS", "StiffnessSpread", "TendonRecord", "frozen",
           "manifest_json", "read_manifest", "record_fields", "to_json"]
__all__ += ["PlateModifier", "PrinterRecord", "TableProvenance"]
