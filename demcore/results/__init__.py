"""Results as data: netCDF files of a case (``io``: variables with units, attributes,
checkpoints, atomic writes, locks), VTK for ParaView (``vtk``), and a study folder combined
into one xarray Dataset (``store``).

May import: :mod:`demcore.protocol`, :mod:`demcore.engine`, :mod:`demcore.errors`.
"""
