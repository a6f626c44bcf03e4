"""Place recognition from ceiling images (Tièche, Ghai, Hügli): a topological map of sites.

Pure core, arrays in and answers out (no files, no zenoh):

    correlation   the correlation coefficient (zero-mean NCC) and the three searches F, S, S2
    templates     automatic choice of K x K templates (structure, distinctiveness, no light sources)
    model         a site, its references and templates; the whole map (in memory)
    recognition   template scores, the NIL rules, a site's score and the decision rule

The map on disk (a folder, docs/sites.md) is read and written by ``robot.sites.store``.
"""
