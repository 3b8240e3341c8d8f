"""The formation studio and the show builder's domain: generator parameters as models
(``generators``), their preview with the spacing problems per drone (``preview``), uploaded
source files (``uploads``), show documents (``spec``) and the planning job (``jobs``).

Imports planner and server.db/accounts/errors; never server.api or server.cli.
"""
