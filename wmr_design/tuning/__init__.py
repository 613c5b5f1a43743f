"""Design-time tuning tools: step metrics, Ziegler-Nichols, PSO, fuzzy design aids.

Modules are imported on demand (``from wmr_design.tuning import step``); this
package imports nothing itself.
"""
