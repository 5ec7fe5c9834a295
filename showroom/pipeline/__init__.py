"""The product flow as typed stages (load → region → recolour → render → cross-validate →
report → export), each callable on its own; :func:`showroom.pipeline.product.run_product` runs
them and :class:`showroom.pipeline.options.ProductOptions` says what a run is asked to do.

The command line, the web server, the batch runner and :func:`showroom.product` all call these
stages; none of them holds colour science or rendering logic of its own.
"""
