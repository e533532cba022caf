/*
 * fixed_trig.c - sin, cos, atan2 and angle wrapping on q16 radians.
 *
 * Maximum error (LSB = 2^-16), measured against <math.h> in binary64 over every
 * 7th q16 angle in [-4 pi, 4 pi] plus edge cases (tests/unit/test_fixed_trig.c
 * asserts these bounds):
 *   q16_sin, q16_cos, q16_sincos : <= 0.502 LSB (0.5 of it is the final rounding;
 *                                  exhaustively over all 2^32 inputs: 0.50015)
 *   q16_atan2                    : <= 0.53 LSB
 *   q16_wrap_pi                  : <= 0.5 LSB (exact rounding of the true wrap)
 * The input is taken as the exact angle x / 2^16 rad, for any q16 value (the
 * error does not grow with |x|: the reduction keeps 2^-34 turn).
 *
 * Method.
 * sin/cos: the angle is turned into a phase in 2^-64 turns by one modular
 *   64-bit multiply with round(2^48 / (2 pi)) (error <= 2^-34 turn for all
 *   q16 inputs); the top 2 bits give the quadrant, the next 8 a cell of a
 *   quarter-wave table SIN_Q30[i] = round(2^30 sin(i pi / 512)), i = 0..256;
 *   the rest is the offset d < pi/512 rad inside the cell, and
 *   sin(a + d) = sin a cos d + cos a sin d with cos d = 1 - d^2/2,
 *   sin d = d - d^3/6 (truncation < 1e-10), cos a read from the same table.
 *   Intermediates in Q30 (int64), one rounding to q16 at the end.
 * atan2: octant reduction on magnitudes; t = min/max in Q32 (one 64-bit
 *   unsigned division); table ATAN_Q30[i] = round(2^30 atan(i / 512)),
 *   i = 0..512 (stored as anchors, cell midpoints and int8 remainders, see atan_q30), linear interpolation (error <= h^2/8 * 0.65 = 3.1e-7 rad);
 *   octant reconstruction with pi in Q30; one rounding to q16.
 * wrap_pi: k = floor((x + pi) / (2 pi)) with 2 pi in Q46 (int64 division),
 *   x - 2 pi k in Q46, one rounding to q16.
 * The tables were generated offline (Python, 60-digit pi); they are constant
 * data, no floating point is used here.
 */
#include "fixed/fixed.h"

/* The quarter-wave table SIN_Q30[k] = round(2^30 sin(k pi / 512)), k = 0..256, stored as
 * its even entries SIN_EVEN[j] = SIN_Q30[2 j] and, for each odd entry, a small correction:
 * SIN_Q30[2 j + 1] = m + round(m SIN_K / 2^30) + SIN_ODD_E[j], m = floor((SIN_Q30[2 j] +
 * SIN_Q30[2 j + 2]) / 2), SIN_K = 20213 ~ 2^30 (1 - cos h) / cos h with h = pi / 512 (the
 * midpoint of a chord of the sine lies cos h times the sine at the middle), |SIN_ODD_E| <= 1.
 * Equal to the table on all 257 entries (checked when the data was generated, and by
 * q16_sincos's results on all 2^32 inputs against the plain table): 644 bytes instead of
 * 1,028. */
#define SIN_K 20213u
static const int32_t SIN_EVEN[129] = {
    0, 13176464, 26350943, 39521455, 52686014, 65842639,
    78989349, 92124163, 105245103, 118350194, 131437462, 144504935,
    157550647, 170572633, 183568930, 196537583, 209476638, 222384147,
    235258165, 248096755, 260897982, 273659918, 286380643, 299058239,
    311690799, 324276419, 336813204, 349299266, 361732726, 374111709,
    386434353, 398698801, 410903207, 423045732, 435124548, 447137835,
    459083786, 470960600, 482766489, 494499676, 506158392, 517740883,
    529245404, 540670223, 552013618, 563273883, 574449320, 585538248,
    596538995, 607449906, 618269338, 628995660, 639627258, 650162530,
    660599890, 670937767, 681174602, 691308855, 701339000, 711263525,
    721080937, 730789757, 740388522, 749875788, 759250125, 768510122,
    777654384, 786681534, 795590213, 804379079, 813046808, 821592095,
    830013654, 838310216, 846480531, 854523370, 862437520, 870221790,
    877875009, 885396022, 892783698, 900036924, 907154608, 914135678,
    920979082, 927683790, 934248793, 940673101, 946955747, 953095785,
    959092290, 964944360, 970651112, 976211688, 981625251, 986890984,
    992008094, 996975812, 1001793390, 1006460100, 1010975242, 1015338134,
    1019548121, 1023604567, 1027506862, 1031254418, 1034846671, 1038283080,
    1041563127, 1044686319, 1047652185, 1050460278, 1053110176, 1055601479,
    1057933813, 1060106826, 1062120190, 1063973603, 1065666786, 1067199483,
    1068571464, 1069782521, 1070832474, 1071721163, 1072448455, 1073014240,
    1073418433, 1073660973, 1073741824,
};
static const int8_t SIN_ODD_E[128] = {
    0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 1, 0, 0, 1, 0, 0,
    0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0,
    1, 0, 1, 0, 0, 1, 1, 0, 1, 0, 1, 0, 0, 0, 0, 1,
    1, 0, 0, 0, 0, 1, 1, 0, 1, 1, 1, 0, 0, 1, 0, 0,
    1, 0, 0, 1, 0, 0, 1, 1, 0, 1, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0,
    1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 1, 1, 0, 0, 1, 0,
    1, 1, 0, 0, 1, 1, 1, 0, 1, 1, 0, 0, 1, 1, 1, 1,
};

/* SIN_Q30[2 j + 1], j in [0, 127] (m >= 0: unsigned). */
static inline int64_t sin_odd(uint32_t j)
{
    const uint64_t m = ((uint64_t)SIN_EVEN[j] + (uint64_t)SIN_EVEN[j + 1u]) >> 1;
    return (int64_t)(m + ((m * SIN_K + ((uint64_t)1 << 29)) >> 30)) + SIN_ODD_E[j];
}

/* sin and cos of the start of cell idx in [0, 255]: SIN_Q30[idx] and SIN_Q30[256 - idx]
 * (both even or both odd). */
static inline void cell_sin_cos(uint32_t idx, int64_t *sa, int64_t *ca)
{
    if ((idx & 1u) == 0u) {
        *sa = SIN_EVEN[idx >> 1];
        *ca = SIN_EVEN[128u - (idx >> 1)];
    } else {
        *sa = (int64_t)sin_odd(idx >> 1);
        *ca = (int64_t)sin_odd(127u - (idx >> 1));   /* 256 - idx = 2 (127 - idx / 2) + 1 */
    }
}

/* ATAN_Q30[i] = round(2^30 atan(i / 512)), i = 0..512, stored bit-exactly in three parts to
 * save flash (900 bytes; 2052 as a plain table, 1286 as anchors + int16 residuals before):
 * every 8th entry in ATAN_ANCHOR_Q30[i / 8]; per cell of 8 the residual of its midpoint
 * against the chord between its two anchors, ATAN_MID[j] (0 <= . < 2^15); and for every
 * entry off the anchors an int8 remainder against the chord plus the parabola through that
 * midpoint residual,
 *   ATAN_Q30[i] = A[j] + (((A[j+1] - A[j]) * r) >> 3) + ((MID[j] * r (8 - r)) >> 4)
 *                 + ATAN_R8[7 j + r - 1],   j = i / 8, r = i % 8 != 0
 * (|remainder| <= 64: the chord residual is close to a parabola over a cell, as atan'' varies
 * little across it). atan_q30() rebuilds an entry; checked against the full table for all
 * 513 entries, and q16_atan2 against the two-part version on 33.8 M inputs. */
static const int32_t ATAN_ANCHOR_Q30[65] = {
    0, 16775851, 33543516, 50294833, 67021687, 83716036,
    100369930, 116975536, 133525159, 150011262, 166426484, 182763663,
    199015846, 215176309, 231238569, 247196400, 263043837, 278775192,
    294385059, 309868320, 325220151, 340436023, 355511705, 370443267,
    385227074, 399859787, 414338361, 428660037, 442822340, 456823070,
    470660297, 484332355, 497837829, 511175551, 524344587, 537344232,
    550173994, 562833591, 575322936, 587642129, 599791448, 611771334,
    623582386, 635225352, 646701114, 658010682, 669155185, 680135863,
    690954054, 701611191, 712108791, 722448447, 732631822, 742660643,
    752536690, 762261796, 771837835, 781266719, 790550395, 799690833,
    808690030, 817549999, 826272767, 834860371, 843314857
};
static const int16_t ATAN_MID[64] = {
    512, 1535, 2552, 3562, 4563, 5549, 6520, 7473, 8404, 9312,
    10196, 11051, 11876, 12671, 13433, 14161, 14855, 15513, 16135, 16720,
    17266, 17776, 18249, 18685, 19085, 19447, 19774, 20066, 20323, 20549,
    20741, 20902, 21033, 21135, 21210, 21257, 21281, 21280, 21256, 21211,
    21145, 21061, 20959, 20840, 20706, 20559, 20397, 20224, 20040, 19845,
    19641, 19429, 19210, 18984, 18752, 18515, 18274, 18029, 17780, 17530,
    17278, 17023, 16768, 16512
};
static const int8_t ATAN_R8[448] = {
    -56, -63, -40, 0, 41, 64, 56, -56, -64, -40, 0, 40, 64, 57,
    -55, -63, -39, 0, 40, 64, 56, -54, -62, -39, 0, 41, 64, 56,
    -54, -62, -38, 0, 39, 62, 54, -52, -60, -38, 0, 39, 62, 54,
    -52, -60, -37, 0, 39, 60, 53, -51, -58, -36, 0, 38, 59, 52,
    -49, -57, -35, 0, 37, 58, 51, -49, -55, -34, 0, 36, 57, 50,
    -47, -54, -34, 0, 35, 54, 49, -45, -52, -33, 0, 33, 52, 46,
    -43, -50, -31, 0, 32, 51, 45, -42, -49, -30, 0, 31, 49, 44,
    -39, -45, -28, 0, 30, 47, 41, -38, -44, -26, 0, 29, 46, 39,
    -37, -42, -26, 0, 27, 42, 37, -34, -39, -25, 0, 26, 41, 36,
    -33, -38, -23, 0, 24, 38, 33, -30, -35, -22, 0, 21, 35, 30,
    -28, -33, -20, 0, 22, 33, 30, -27, -30, -18, 0, 20, 32, 28,
    -23, -27, -16, 0, 19, 30, 26, -21, -25, -16, 0, 17, 27, 23,
    -21, -24, -15, 0, 15, 25, 22, -18, -21, -13, 0, 15, 22, 19,
    -16, -19, -12, 0, 13, 20, 17, -13, -16, -10, 0, 11, 17, 16,
    -13, -14, -8, 0, 11, 16, 14, -12, -13, -8, 0, 9, 13, 12,
    -9, -10, -6, 0, 7, 12, 10, -7, -8, -4, 0, 7, 10, 9,
    -5, -6, -3, 0, 5, 8, 8, -4, -5, -3, 0, 4, 6, 6,
    -2, -3, -2, 0, 2, 4, 3, -1, -1, 0, 0, 2, 4, 3,
    0, 0, 1, 0, 1, 1, 1, 0, 0, 0, 0, -1, -1, 0,
    2, 2, 2, 0, 0, -1, 0, 5, 4, 3, 0, -2, -3, -3,
    5, 6, 3, 0, -2, -4, -3, 5, 6, 5, 0, -3, -5, -4,
    8, 8, 5, 0, -4, -6, -5, 8, 8, 6, 0, -4, -8, -6,
    8, 9, 6, 0, -5, -9, -7, 9, 10, 6, 0, -6, -10, -8,
    11, 12, 7, 0, -6, -9, -8, 10, 11, 7, 0, -7, -11, -10,
    11, 12, 8, 0, -7, -12, -9, 11, 13, 8, 0, -8, -12, -11,
    12, 13, 8, 0, -8, -13, -11, 13, 15, 9, 0, -8, -13, -12,
    13, 14, 9, 0, -9, -13, -12, 13, 14, 9, 0, -9, -14, -12,
    13, 15, 10, 0, -9, -14, -12, 14, 16, 10, 0, -8, -15, -13,
    14, 15, 10, 0, -8, -15, -12, 15, 16, 10, 0, -9, -15, -13,
    15, 16, 11, 0, -8, -15, -12, 15, 17, 11, 0, -9, -14, -13,
    14, 16, 10, 0, -10, -15, -13, 14, 16, 10, 0, -10, -16, -14,
    14, 16, 10, 0, -10, -16, -13, 15, 17, 10, 0, -9, -16, -14
};

/* ATAN_Q30[i] for i in 0..512, exactly. The chord term is non-negative (atan rises) and
 * below 2^21 * 8 before the shift; the parabola term is below 2^15 * 16 before its shift. */
static int32_t atan_q30(uint32_t i)
{
    const uint32_t j = i >> 3, r = i & 7u;
    int32_t a = ATAN_ANCHOR_Q30[j];
    if (r != 0u) {
        a += (int32_t)(((uint32_t)(ATAN_ANCHOR_Q30[j + 1u] - a) * r) >> 3);
        a += (int32_t)(((uint32_t)ATAN_MID[j] * (r * (8u - r))) >> 4) + ATAN_R8[7u * j + r - 1u];
    }
    return a;
}

#define PHASE_PER_LSB  ((uint64_t)44798133900177u)   /* round(2^48 / (2 pi)): 2^-64 turn per q16 LSB */
#define TWO_PI_Q28     ((uint64_t)1686629713u)       /* round(2 pi * 2^28) */
#define PI_Q30         ((int64_t)3373259426)         /* round(pi * 2^30) */
#define HALF_PI_Q30    ((int64_t)1686629713)         /* round(pi/2 * 2^30) */
#define TWO_PI_Q46     ((int64_t)442139859501778)    /* round(2 pi * 2^46) */
#define PI_Q46         ((int64_t)221069929750889)    /* round(pi * 2^46) */

/* sin and cos of a phase in 2^-64 turns, both in Q30.
 * Scaling and overflow: table values and cos d, sin d are <= 2^30, products
 * <= 2^60, sums <= 2^61 in int64; the offset d <= 6.6e6 (Q30) so d^2 <= 2^46.
 * Results in [-2^30, 2^30], rounded once (ties away from zero). */
static inline void sincos_phase_q30(uint64_t phase, int64_t *s, int64_t *c)
{
    uint32_t quad = (uint32_t)(phase >> 62);
    uint32_t idx = (uint32_t)(phase >> 54) & 0xFFu;
    uint64_t rem = phase & (((uint64_t)1 << 54) - 1u);
    /* d, d2, d3 >= 0: unsigned, so the divisions are plain shifts and a multiply (the same
     * values as the signed divisions they replace) */
    uint64_t ud = (((rem >> 22) * TWO_PI_Q28) + ((uint64_t)1 << 39)) >> 40;           /* Q30 rad */
    uint64_t ud2 = (ud * ud + ((uint64_t)1 << 29)) >> 30;                              /* Q30 */
    uint64_t ud3 = (ud2 * ud + ((uint64_t)1 << 29)) >> 30;                             /* Q30 */
    int64_t d = (int64_t)ud;
    int64_t cosd = ((int64_t)1 << 30) - (int64_t)(ud2 >> 1);
    int64_t sind = d - (int64_t)(ud3 / 6u);
    int64_t sa, ca;                     /* sin and cos of the cell start */
    cell_sin_cos(idx, &sa, &ca);
    int64_t sin_a = fix_rshift_round_s64(sa * cosd + ca * sind, 30u);
    int64_t cos_a = fix_rshift_round_s64(ca * cosd - sa * sind, 30u);
    switch (quad) {
    case 0u:  *s = sin_a;  *c = cos_a;  break;
    case 1u:  *s = cos_a;  *c = -sin_a; break;
    case 2u:  *s = -sin_a; *c = -cos_a; break;
    default:  *s = -cos_a; *c = sin_a;  break;
    }
}

/* Phase of x / 2^16 rad: x * PHASE_PER_LSB mod 2^64 (unsigned arithmetic wraps
 * by definition; (uint64_t)x is x mod 2^64, so negative angles are exact). */
static uint64_t phase_of(q16_t rad)
{
    return (uint64_t)(int64_t)rad * PHASE_PER_LSB;
}

/* Scaling and overflow: see sincos_phase_q30; the Q30 results (<= 2^30) are
 * rounded to q16 (<= 2^16): never saturate. */
/* Not inlined into q16_sin and q16_cos (the compiler would, in this file): then
 * sincos_phase_q30 and the table decoding have this one caller and are inlined here. */
__attribute__((noinline)) void q16_sincos(q16_t rad, q16_t *s, q16_t *c)
{
    int64_t s30;
    int64_t c30;
    sincos_phase_q30(phase_of(rad), &s30, &c30);
    *s = (q16_t)fix_rshift_round_s64(s30, 14u);
    *c = (q16_t)fix_rshift_round_s64(c30, 14u);
}

/* The same sine and cosine before their rounding to q16: Q1.30 (error <= ~2^-29 + the table's;
 * what a smooth product needs, e.g. the momentum M(theta) theta_dot of arm_observer.c, whose
 * q16 cosine would step by 1 LSB every few micro-radians). */
void q30_sincos(q16_t rad, int32_t *s, int32_t *c)
{
    int64_t s30;
    int64_t c30;
    sincos_phase_q30(phase_of(rad), &s30, &c30);
    *s = (int32_t)s30;
    *c = (int32_t)c30;
}

/* Scaling and overflow: as q16_sincos. */
q16_t q16_sin(q16_t rad)
{
    q16_t s;
    q16_t c;
    q16_sincos(rad, &s, &c);
    return s;
}

/* cos x: q16_sincos's cosine. (It was the sine of the phase a quarter turn on, which takes
 * the same table cell and offset and the next quadrant's case: the same value on all 2^32
 * inputs. One caller of sincos_phase_q30 lets the compiler inline it into q16_sincos.)
 * Scaling and overflow: as q16_sincos. */
q16_t q16_cos(q16_t rad)
{
    q16_t s;
    q16_t c;
    q16_sincos(rad, &s, &c);
    return c;
}

/* Scaling and overflow: magnitudes |x|, |y| <= 2^31 in uint64; the ratio
 * min/max in Q32 needs min << 32 <= 2^63 (fits); the interpolation product
 * (table step <= 2^21) * (fraction < 2^23) < 2^44. The angle in Q30 is at
 * most pi * 2^30 < 2^32 in int64; rounded to q16 it never saturates. */
q16_t q16_atan2(q16_t y, q16_t x)
{
    uint64_t ax = x < 0 ? (uint64_t)0 - (uint64_t)(int64_t)x : (uint64_t)x;
    uint64_t ay = y < 0 ? (uint64_t)0 - (uint64_t)(int64_t)y : (uint64_t)y;
    uint64_t t;
    uint32_t idx;
    int64_t frac;
    int64_t a;
    if (ax == 0u && ay == 0u) {
        return 0;
    }
    t = (ay <= ax) ? (ay << 32) / ax : (ax << 32) / ay;   /* Q32, in [0, 2^32] */
    idx = (uint32_t)(t >> 23);
    if (idx >= 512u) {
        a = atan_q30(512u);
    } else {
        frac = (int64_t)(t & ((1u << 23) - 1u));
        const int32_t a0 = atan_q30(idx);
        a = a0 + (((int64_t)(atan_q30(idx + 1u) - a0) * frac + ((int64_t)1 << 22)) >> 23);
    }
    if (ay > ax) {
        a = HALF_PI_Q30 - a;
    }
    if (x < 0) {
        a = PI_Q30 - a;
    }
    if (y < 0) {
        a = -a;
    }
    return (q16_t)fix_rshift_round_s64(a, 14u);
}

/* Scaling and overflow: x * 2^30 <= 2^61 and x * 2^30 + pi (Q46) fit int64;
 * |k| <= 5216, k * 2pi (Q46) < 2^62; the remainder in [-pi, pi) Q46 rounds
 * to [-205887, 205887]: never saturates. Rounding error of 2 pi in Q46 times
 * |k| stays below 2^-33 rad. Uses one int64 division (__aeabi_ldivmod). */
q16_t q16_wrap_pi(q16_t rad)
{
    int64_t big = (int64_t)rad * ((int64_t)1 << 30);
    int64_t n = big + PI_Q46;
    int64_t k = n / TWO_PI_Q46;
    if (n % TWO_PI_Q46 < 0) {
        k--;             /* floor division */
    }
    return (q16_t)fix_rshift_round_s64(big - k * TWO_PI_Q46, 30u);
}
