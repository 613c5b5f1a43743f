"""The report's vision and planning section: figures 2-4 and its tables."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from wmr_design.config import Config, default_scenario  # noqa: E402
from wmr_design.reports.build import SECTION_MODULES, ReportContext, Section  # noqa: E402
from wmr_design.reports.sections import planning  # noqa: E402


def test_planning_section_has_figs_2_to_4_and_an_accurate_detection(tmp_path: Path):
    import matplotlib.pyplot as plt

    assert "wmr_design.reports.sections.planning" in SECTION_MODULES
    ctx = ReportContext(config=Config(), scenario=default_scenario(), seed=0, quick=True,
                        out_dir=tmp_path)
    sec = planning.build(ctx)
    try:
        assert isinstance(sec, Section)
        assert set(sec.figures) == {"fig2_detected_scene", "fig3_visibility_graph",
                                    "fig4_astar_path"}
        errors = {row[0]: row[3] for row in sec.tables["pose"].rows}
        assert abs(errors["x [m]"]) < 0.01 and abs(errors["y [m]"]) < 0.01
        assert all(row[2] >= 0.9 for row in sec.tables["obstacles_iou"].rows)
        summary = dict(sec.tables["summary"].rows)
        # the map from the frame is within a few pixels of the true one, so are the paths
        assert abs(summary["A* path length on the detected map [m]"]
                   - summary["A* path length on the true map [m]"]) < 0.05
    finally:
        for fig in sec.figures.values():
            plt.close(fig)
