"""Request dependencies: the session, settings, engine, blob store and dispatcher.

The resources are built once by the app's lifespan (:func:`app.main.create_app`) and
kept on ``app.state``; these functions hand them to the endpoints.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy import Engine
from sqlalchemy.orm import Session

from app.blobstore import BlobStore
from app.db import get_db
from app.dispatcher import Dispatcher
from app.settings import Settings


async def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_engine(request: Request) -> Engine:
    return request.app.state.engine


async def get_blob_store(request: Request) -> BlobStore:
    return request.app.state.blobs


async def get_dispatcher(request: Request) -> Dispatcher:
    return request.app.state.dispatcher


# scope="function": the commit runs when the endpoint returns, before the response is
# sent, so the client never sees a success that was not committed.
SessionDep = Annotated[Session, Depends(get_db, scope="function")]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
EngineDep = Annotated[Engine, Depends(get_engine)]
BlobStoreDep = Annotated[BlobStore, Depends(get_blob_store)]
DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]
