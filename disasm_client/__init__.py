"""A typed Python client of the disasm REST API (httpx), for MES integrators.

```python
from disasm_client import DisasmClient

with DisasmClient("http://planner:8000", api_key="...") as api:
    asm = api.upload_assembly("product.zip", manifest={"units": "mm"}, external_id="PRODUCT-7")
    job = api.submit_job(asm.id, external_id="WO-4711", priority=5,
                         planned_start="2026-03-02T06:00:00Z")
    job = api.wait(job.id)                     # polls with back-off, honours Retry-After
    xml = api.schedule_xml(job.id)             # B2MML OperationsSchedule
```

Written on ``openapi/openapi.json``; ``tests/client/test_client_drift.py`` fails when a model's
fields or a route the client calls no longer match the document.
"""

from disasm_client.client import ROUTES, ApiError, DisasmClient
from disasm_client.models import Assembly, Delivery, Job, JobPage, Webhook, WebhookCreated
from disasm_client.webhooks import SignatureError, verify_webhook

__all__ = [
    "ROUTES",
    "ApiError",
    "Assembly",
    "Delivery",
    "DisasmClient",
    "Job",
    "JobPage",
    "SignatureError",
    "Webhook",
    "WebhookCreated",
    "verify_webhook",
]
