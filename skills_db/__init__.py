"""The knowledge base: SQLAlchemy models, engine setup, repository functions, weight blobs.

Knows nothing about torch training or pymunk (docs/architecture.md).
"""

from lifelong.skills_db import repository
from lifelong.skills_db.bundle import BundleError, Imported, export_bundle, import_bundle, read_bundle
from lifelong.skills_db.database import DEFAULT_PATH, database_url, open_engine, schema_head, shown_url
from lifelong.skills_db.errors import Conflict, CorruptWeights, KnowledgeBaseError, NotFound, SchemaTooNew
from lifelong.skills_db.repository import NewRun, NewSkill

__all__ = ["DEFAULT_PATH", "BundleError", "Conflict", "CorruptWeights", "Imported", "KnowledgeBaseError", "NewRun",
           "NewSkill", "NotFound", "SchemaTooNew", "database_url", "export_bundle", "import_bundle", "open_engine",
           "read_bundle", "repository", "schema_head", "shown_url"]
