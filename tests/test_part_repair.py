"""The part repair (``fabgen.parts.catalog``): a review's findings repaired one at a time, and
together once a part has taken many reviews."""

from __future__ import annotations

import collections


def test_a_rib_of_thin_webs_has_its_findings_repaired_together(tmp_path, monkeypatch):
    """A rib of 1.0 mm struts on a 1.0 mm sheet has dozens of webs under the machine's
    minimum: repaired one per review it took 397 reviews (two passes of the 200 allowed);
    after its first SINGLE_REPAIR_ROUNDS the findings 15 mm apart go together."""
    import fabgen.parts.catalog as catalog
    import fabgen.review as review
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    spec = tmp_path / "thin.toml"
    spec.write_text('name = "thin"\n[wing]\nhalf_span_cells = 2\n'
                    "[structure]\nstrut_width_mm = 1.0\nsheet_thickness_mm = 1.0\n")
    reviews: collections.Counter = collections.Counter()
    findings = review.part_findings

    def counted(flat, *args, **kwargs):
        reviews[flat.part_id] += 1
        return findings(flat, *args, **kwargs)

    monkeypatch.setattr(review, "part_findings", counted)
    catalog.parts_catalog(wing_from_spec(load_spec(spec)))
    assert catalog.SINGLE_REPAIR_ROUNDS < reviews["RU1"] < 200, reviews
