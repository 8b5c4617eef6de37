"""Request and response models of the REST API (pydantic; they define the OpenAPI document)."""
