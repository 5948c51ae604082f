"""After (or beside) a run, on the host: its netCDF forms (:mod:`.io`), measurements on saved
frames (:mod:`.recorders`), comparison with reference data (:mod:`.reference`) and pictures
(:mod:`.plot`)."""
