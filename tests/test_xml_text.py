"""The 3MF writer's own XML escaping reads back through a real XML parser."""

from xml.etree import ElementTree as ET

import pytest

from fabgen.export.threemf import _attr, escape


@pytest.mark.parametrize("text", ['a&b<c>"d\'', "x\ny\tz\r", "flexure-01", "Ω \"q\" & <r>", ""])
def test_escaped_text_and_attributes_read_back(text):
    element = ET.fromstring(f"<a v={_attr(text)}>{escape(text)}</a>")
    assert element.get("v") == text
    assert (element.text or "") == text.replace("\r", "\n")  # XML normalises CR in text content
