"""The configuration reference page is the schema's own text."""

from pathlib import Path

from piezocantilever.config.schema import SCHEMA, reference

PAGE = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"


def test_the_reference_page_is_generated_from_the_schema():
    assert PAGE.read_text() == reference() + "\n", (
        "regenerate docs/configuration.md from piezocantilever.config.schema.reference()")


def test_every_key_has_a_unit_a_source_and_a_meaning():
    for k in SCHEMA:
        assert k.unit and k.source and k.help, k.where
        assert f"`{k.name}`" in reference()
