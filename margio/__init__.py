"""What bie, hmc and the workflow share without importing each other.

* :mod:`margio.tables` — the bie → hmc table contract (file names, columns,
  the slit and its accessible region, the rules every table obeys), used by the
  writer (``python -m bie migration-table | collision-table``) and the reader
  (:mod:`hmc.tables`) alike, so a table that hmc would refuse cannot be written;
* :mod:`margio.files` — atomic output (temporary file in the same folder, then
  rename; nothing left behind on failure) and the CSV number format;
* :mod:`margio.runfolder` — the suspension run folder (series, checkpoint, summary);
* :mod:`margio.timeseries` — estimators of correlated series (burn-in, tau_int, batch
  means, the slow-mode error) that the suspension's stopping rule and the statistics share;
* :mod:`margio.threads` — thread limits.
"""
