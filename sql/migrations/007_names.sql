-- Names: one rule for the server and the schema. The server's CheckName
-- (server/src/validation.h) and this check give the same answer for every
-- name (a test holds them to it): 1-200 characters, counted as code points;
-- no leading or trailing space; no control character (U+0001-U+001F,
-- U+007F-U+009F; U+0000 cannot be stored); no invisible formatting character
-- (Unicode category Cf, such as U+200B, U+202E and U+FEFF, and the
-- separators U+2028, U+2029). PostgreSQL's UTF8 encoding refuses invalid
-- UTF-8 by itself.
--
-- NOT VALID: names stored under the earlier rule stay, and are still read and
-- answered through the API; every new or changed name follows this rule.
ALTER DOMAIN roar.name DROP CONSTRAINT name_check;
ALTER DOMAIN roar.name ADD CONSTRAINT name_valid CHECK (
  char_length(VALUE) BETWEEN 1 AND 200
  AND VALUE = btrim(VALUE, ' ')
  AND VALUE !~ '[\u0001-\u001f\u007f-\u009f\u00ad\u0600-\u0605\u061c\u06dd\u070f\u08e2\u180e\u200b-\u200f\u2028-\u202e\u2060-\u2064\u2066-\u206f\ufeff\ufff9-\ufffb\U000110bd\U000110cd\U00013430-\U0001343f\U0001bca0-\U0001bca3\U0001d173-\U0001d17a\U000e0001\U000e0020-\U000e007f]'
) NOT VALID;
