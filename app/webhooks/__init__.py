"""Webhooks for a factory MES (issue 14): Standard Webhooks signatures, the outbox written in
the transaction of each job state change, the senders in the workers, allowed hosts."""
