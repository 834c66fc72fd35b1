/*
 * Line output without printf: text, unsigned integers and fixed-point decimals written into a
 * caller's buffer, one line at a time over semihosting.
 * Part of pdcodegen's firmware example (not generated).
 */
#ifndef TEXT_H
#define TEXT_H

#include <stdint.h>

/* Each writes at p and returns the end of what it wrote. */
char *text_put(char *p, const char *text);
char *text_uint(char *p, uint64_t value);
char *text_fixed(char *p, double value); /* nine decimals, exact to 5e-10; "nan" beyond 1e9 */
char *text_floats(char *p, const char *key, const float *values, int count); /* key=a,b,.. */

/* Ends the line at `end` and sends line..end to the host. */
void text_line(char *line, char *end);

#endif /* TEXT_H */
