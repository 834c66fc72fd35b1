/*
 * Line output without printf (see text.h). Part of pdcodegen's firmware example (not generated).
 */
#include "text.h"

#include "semihosting.h"

char *text_put(char *p, const char *text)
{
    while (*text != '\0') {
        *p++ = *text++;
    }
    return p;
}

char *text_uint(char *p, uint64_t value)
{
    char digits[20];
    int n = 0;
    do {
        digits[n++] = (char)('0' + (int)(value % 10u));
        value /= 10u;
    } while (value != 0u);
    while (n > 0) {
        *p++ = digits[--n];
    }
    return p;
}

char *text_fixed(char *p, double value)
{
    uint64_t scaled;
    uint32_t fraction;
    uint32_t unit;
    if (!((value > -1e9) && (value < 1e9))) {
        return text_put(p, "nan");
    }
    if (value < 0.0) {
        *p++ = '-';
        value = -value;
    }
    scaled = (uint64_t)(value * 1e9 + 0.5);
    p = text_uint(p, scaled / 1000000000u);
    *p++ = '.';
    fraction = (uint32_t)(scaled % 1000000000u);
    for (unit = 100000000u; unit > 0u; unit /= 10u) {
        *p++ = (char)('0' + (int)(fraction / unit % 10u));
    }
    return p;
}

char *text_floats(char *p, const char *key, const float *values, int count)
{
    int i;
    p = text_put(p, key);
    for (i = 0; i < count; ++i) {
        if (i > 0) {
            *p++ = ',';
        }
        p = text_fixed(p, (double)values[i]);
    }
    return p;
}

void text_line(char *line, char *end)
{
    *end++ = '\n';
    *end = '\0';
    semihosting_write(line);
}
