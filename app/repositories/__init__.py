"""All database queries, one module per table. Repositories flush, never commit."""
