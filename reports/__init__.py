"""Reports of debond sweeps: the study's figures (PNG, PDF) and one report.html.

:func:`reports.report.build_report` (``debond report DIR``) draws them from a sweep's folder;
the figure modules are :mod:`reports.curves` (k0 and micro-mechanics against xi),
:mod:`reports.fabric_plots` (directional force distributions), :mod:`reports.bonds` (rupture
modes, bonds broken during preparation), :mod:`reports.stress` (Mohr circles, failure),
:mod:`reports.fault` (the fault answer: the rock against its measured window, the slip
tendency of a pre-existing fault, k0 inside its window, phi' and c against xi),
:mod:`reports.size` (final k0 against the grain count) and :mod:`reports.theory` (the DEM
against the two-phase theory measured on each case's packing); :mod:`reports.style` holds
the sizes, fonts, labels and output (200 dpi PNG, vector PDF) they share, and
:mod:`reports.plot` draws ``debond plot``'s k0(xi) of result files.
"""
