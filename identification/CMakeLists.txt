# Parameter identification (Ceres): issue 4. Nothing is built here yet.
