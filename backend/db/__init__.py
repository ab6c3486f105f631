"""Database layer: engine and sessions (`engine`), typed ORM tables (`models`)."""
