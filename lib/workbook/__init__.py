"""The workbook's tooling: figures, the explorer, the report, the benchmark and the stress test.

Modules

``plots``       figures of the paper's study and the case study (each takes an ``ax`` and returns it)
``gap_plots``   figures of the sim-to-real diagnosis and the campaign
``explorer``    the reconstruction explorer as plain functions (settings in, figure and numbers out)
``panel``       the explorer's ipywidgets panel around those functions
``report``      every numbered notebook through papermill, and the HTML pages
``closing``     the numbered notebooks' closing "Found" sections, written from their results
                (``closing_tarm``: those of notebooks 03 and 04)
``index_page``  ``reports/index.html``: what was found, the claims, the figures, the pages
``cache``       long results (notebook 08's runs) kept under a key of the lib sources, table and settings
``bench``       ``python -m lib bench``: speed and memory against the targets
``bench_peer``  the open-source peer (pycrash), run in its own environment
``reference_sim`` the same accident integrated by solve_ivp (the simulator's reference)
``memory``      peak memory of a process and its live children
``stress``      random accidents end to end over a wide range: does any phase stall?
"""

__all__ = []
