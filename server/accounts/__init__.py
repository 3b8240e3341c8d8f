"""Accounts and access: password hashing, users, browser sessions, API tokens, CSRF tokens,
the login rate limit, courses and enrolments, the audit log, roster import and demo data."""
