"""A validation report as JUnit XML, so CI systems show every check as a test case."""

from __future__ import annotations

from xml.etree import ElementTree as ET


def export_junit(results, suite_name: str = "fabgen validate") -> bytes:
    """JUnit XML: one ``<testsuite>`` per finger, one ``<testcase>`` per check.

    ``results`` are :class:`fabgen.validation.CheckResult`-like records (finger,
    item, check, passed, measured, required); a failed check carries a
    ``<failure>`` with what was measured and what was required.
    """
    root = ET.Element("testsuites", name=suite_name)
    fingers: dict[str, list] = {}
    for r in results:
        fingers.setdefault(r.finger, []).append(r)
    total = failed = 0
    for finger, rows in fingers.items():
        failures = sum(not r.passed for r in rows)
        suite = ET.SubElement(root, "testsuite", name=f"{suite_name}: {finger}",
                              tests=str(len(rows)), failures=str(failures), errors="0", skipped="0")
        for r in rows:
            case = ET.SubElement(suite, "testcase", classname=f"{finger}.{r.item}", name=r.check)
            if not r.passed:
                failure = ET.SubElement(case, "failure", message=f"{r.check}: {r.measured}")
                failure.text = f"measured: {r.measured}\nrequired: {r.required}\n"
        total += len(rows)
        failed += failures
    root.set("tests", str(total))
    root.set("failures", str(failed))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"
