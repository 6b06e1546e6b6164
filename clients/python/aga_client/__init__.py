"""Python client for agad, the AGA job daemon (standard library only).

    from aga_client import Client
    c = Client("http://127.0.0.1:8470")
    job_id = c.submit("simulate", spec)
    c.wait(job_id)
    summary = c.result(job_id)["summary"]
"""
from .client import AgaError, Client, DEFAULT_URL, Table, describe_progress

__all__ = ["AgaError", "Client", "DEFAULT_URL", "Table", "describe_progress"]
__version__ = "0.1.0"
