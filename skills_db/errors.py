"""Knowledge-base errors, each with a message a user can act on."""


class KnowledgeBaseError(Exception):
    """Base of skills_db errors."""


class NotFound(KnowledgeBaseError, LookupError):
    """No such task or skill (the message suggests close names)."""


class Conflict(KnowledgeBaseError, ValueError):
    """The write would break an invariant (duplicate name, task still in use, unknown constituent)."""


class CorruptWeights(KnowledgeBaseError):
    """A stored weight blob does not match its sha256."""


class SchemaTooNew(KnowledgeBaseError):
    """The database was written by a newer version of lifelong."""
