/* Reads doubles from standard input and prints qg_sincos of each (sin, cos), %.17g. */
#include <stdio.h>

#include "tiles.h"

int main(void)
{
    double a, s, c;
    while (scanf("%lf", &a) == 1) {
        qg_sincos(a, &s, &c);
        printf("%.17g %.17g\n", s, c);
    }
    return 0;
}
