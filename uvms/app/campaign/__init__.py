"""Campaigns: parameter sweeps and Monte Carlo studies of a mission, run on Dask.

:mod:`~uvms.app.campaign.spec` reads a campaign file and expands its runs,
:mod:`~uvms.app.campaign.worker` runs one on a worker, :mod:`~uvms.app.campaign.engine`
distributes them and keeps the rows, :mod:`~uvms.app.campaign.table` writes the table and
:mod:`~uvms.app.campaign.report` the figures and pass rates. docs/campaigns.md is the guide.
"""
