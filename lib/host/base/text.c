/* SPDX-License-Identifier: MIT */
/* text.c -- which bytes may reach a terminal.  Names and diagnostics are
 * untrusted text; a byte that a terminal interprets (C0, DEL, C1 controls,
 * or anything that is not well-formed UTF-8 and might be read as C1 by an
 * 8-bit terminal) is refused in names and escaped in messages. */
#include <string.h>

#include "mdpm/mdpm.h"

/* Length of the well-formed, printable UTF-8 sequence at s[0..n), or 0. */
size_t mdpm_text_seq(const void *s, size_t n)
{
    const uint8_t *p = (const uint8_t *)s;
    uint32_t b, c;
    size_t len, i;
    if (n == 0)
        return 0;
    b = p[0];
    if (b < 0x80u)
        return b >= 0x20u && b != 0x7fu;
    len = b >= 0xf0u ? 4u : b >= 0xe0u ? 3u : b >= 0xc2u ? 2u : 0u;
    if (len == 0 || b > 0xf4u || n < len)
        return 0;
    c = b & (0x7fu >> len);
    for (i = 1; i < len; i++) {
        if ((p[i] & 0xc0u) != 0x80u)
            return 0;
        c = c << 6 | (p[i] & 0x3fu);
    }
    /* The smallest code point of each length rejects overlong forms; for two
     * bytes it is U+00A0, which also rejects the C1 controls U+0080..U+009F.
     * c >> 11 == 0x1b is the surrogate range U+D800..U+DFFF. */
    if (c < (len == 2 ? 0xa0u : len == 3 ? 0x800u : 0x10000u) || c > 0x10ffffu ||
        c >> 11 == 0x1bu)
        return 0;
    return len;
}

size_t mdpm_text_check(const void *s, size_t n)
{
    const uint8_t *p = (const uint8_t *)s;
    size_t i = 0, k;
    while (i < n && (k = mdpm_text_seq(p + i, n - i)) != 0)
        i += k;
    return i;
}

/* A printable sequence that still changes how a terminal shows the text
 * around it: the byte-order mark U+FEFF and the bidirectional controls
 * U+061C, U+200E, U+200F, U+202A..U+202E and U+2066..U+2069 (which can make
 * a name read as another, "Trojan Source").  Escaped on display only; names
 * that hold them stay valid. */
static int display_control(const uint8_t *p, size_t k)
{
    if (k == 2)
        return p[0] == 0xd8u && p[1] == 0x9cu;
    if (k != 3)
        return 0;
    if (p[0] == 0xefu)
        return p[1] == 0xbbu && p[2] == 0xbfu;
    if (p[0] != 0xe2u)
        return 0;
    return (p[1] == 0x80u && (p[2] == 0x8eu || p[2] == 0x8fu || (p[2] >= 0xaau && p[2] <= 0xaeu))) ||
           (p[1] == 0x81u && p[2] >= 0xa6u && p[2] <= 0xa9u);
}

size_t mdpm_escape(char *dst, size_t cap, const void *src, size_t n)
{
    static const char hex[] = "0123456789abcdef";
    const uint8_t *p = (const uint8_t *)src;
    size_t out = 0, i = 0;
    while (i < n) {
        size_t k = mdpm_text_seq(p + i, n - i);
        if (display_control(p + i, k))
            k = 0; /* each of its bytes as \xNN */
        size_t need = k ? k : 4;
        /* Stop before a character that would not fit whole: never a
         * truncated sequence or half an escape. */
        if (dst && cap && out + need >= cap) {
            dst[out] = 0;
            return out;
        }
        if (dst) {
            if (k) {
                memcpy(dst + out, p + i, k);
            } else {
                dst[out] = '\\';
                dst[out + 1] = 'x';
                dst[out + 2] = hex[p[i] >> 4];
                dst[out + 3] = hex[p[i] & 15u];
            }
        }
        out += need;
        i += k ? k : 1;
    }
    if (dst && cap)
        dst[out] = 0;
    return out;
}
