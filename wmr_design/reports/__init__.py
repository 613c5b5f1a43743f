"""The generated report: ``wmr-design report`` writes ``reports/`` from result objects.

:mod:`.build` holds the registry of sections (``SECTION_MODULES``) and
:func:`.build.build_report`; each section module under :mod:`.sections` has
``TITLE`` and ``build(ctx) -> Section``.
"""
