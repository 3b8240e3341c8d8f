"""``GET|POST /tokens``, ``DELETE /tokens/{id}``: the current user's API tokens."""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from server.accounts.tokens import create_token, revoke_token, tokens_of
from server.api.deps import CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate
from server.api.schemas import Page as PageOut
from server.api.schemas import TokenCreatedOut, TokenIn, TokenOut

router = APIRouter(prefix="/tokens", tags=["tokens"])


@router.get("", response_model=PageOut[TokenOut], responses={401: {}})
def get_tokens(user: CurrentUser, db: Db, page: Page) -> PageOut[TokenOut]:
    """Your tokens, newest first, with when each was last used (revoked ones too)."""
    return paginate(db, tokens_of(user), page, TokenOut.model_validate)


@router.post("", response_model=TokenCreatedOut, status_code=status.HTTP_201_CREATED,
             responses={401: {}, 422: {}})
def post_token(body: TokenIn, user: CurrentUser, db: Db, state: State) -> TokenCreatedOut:
    """Make a token; its ``secret`` is in this answer only (use it as
    ``Authorization: Bearer <secret>``, e.g. in ``SHOWLAB_TOKEN``)."""
    row, secret = create_token(db, user, body.name,
                               body.lifetime_days or state.settings.token_default_lifetime_days)
    return TokenCreatedOut(token=TokenOut.model_validate(row), secret=secret)


@router.delete("/{token_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={401: {}, 404: {}})
def delete_token(token_id: ObjectId, user: CurrentUser, db: Db) -> Response:
    """Revoke one of your tokens (at once; it stays listed as revoked)."""
    revoke_token(db, user, token_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
