"""Compiled code and disk caches: CasADi functions built to shared libraries, keyed caches."""
