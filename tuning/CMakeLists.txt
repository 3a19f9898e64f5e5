# Gain tuning by optimisation (NLopt): issue 3. Nothing is built here yet.
