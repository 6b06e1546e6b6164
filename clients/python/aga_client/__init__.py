"""Python client for agad, the AGA job daemon (standard library only).

    from aga_client import Client
    with Client("http://127.0.0.1:8470") as c:
        job_id = c.submit("simulate", spec)
        c.wait(job_id)
        summary = c.result(job_id)["summary"]
        print(c.summary(job_id))      # its warnings and headline, with units
"""
from .client import (DEFAULT_URL, AgaError, AgaWarning, Client, Conflict, InvalidJob, NotFound, StoreUnavailable,
                     Table, Unauthorized, describe_progress, format_summary)
from .plots import kepler_propagate, plot_passes, plot_table, plot_tour

__all__ = ["AgaError", "AgaWarning", "Client", "Conflict", "DEFAULT_URL", "InvalidJob", "NotFound", "StoreUnavailable", "Table",
           "Unauthorized",
           "describe_progress", "format_summary", "kepler_propagate", "plot_passes", "plot_table", "plot_tour"]
__version__ = "0.1.0"
