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
 *   i = 0..512 (stored as anchors + int16 residuals, see atan_q30), linear interpolation (error <= h^2/8 * 0.65 = 3.1e-7 rad);
 *   octant reconstruction with pi in Q30; one rounding to q16.
 * wrap_pi: k = floor((x + pi) / (2 pi)) with 2 pi in Q46 (int64 division),
 *   x - 2 pi k in Q46, one rounding to q16.
 * The tables were generated offline (Python, 60-digit pi); they are constant
 * data, no floating point is used here.
 */
#include "fixed/fixed.h"

static const int32_t SIN_Q30[257] = {
    0, 6588356, 13176464, 19764076, 26350943, 32936819,
    39521455, 46104602, 52686014, 59265442, 65842639, 72417357,
    78989349, 85558366, 92124163, 98686491, 105245103, 111799753,
    118350194, 124896179, 131437462, 137973796, 144504935, 151030634,
    157550647, 164064728, 170572633, 177074115, 183568930, 190056834,
    196537583, 203010932, 209476638, 215934457, 222384147, 228825464,
    235258165, 241682010, 248096755, 254502159, 260897982, 267283981,
    273659918, 280025552, 286380643, 292724951, 299058239, 305380268,
    311690799, 317989595, 324276419, 330551034, 336813204, 343062693,
    349299266, 355522689, 361732726, 367929144, 374111709, 380280190,
    386434353, 392573967, 398698801, 404808624, 410903207, 416982319,
    423045732, 429093217, 435124548, 441139496, 447137835, 453119340,
    459083786, 465030947, 470960600, 476872522, 482766489, 488642281,
    494499676, 500338453, 506158392, 511959275, 517740883, 523502998,
    529245404, 534967884, 540670223, 546352205, 552013618, 557654248,
    563273883, 568872310, 574449320, 580004702, 585538248, 591049748,
    596538995, 602005783, 607449906, 612871159, 618269338, 623644239,
    628995660, 634323400, 639627258, 644907034, 650162530, 655393548,
    660599890, 665781362, 670937767, 676068911, 681174602, 686254647,
    691308855, 696337036, 701339000, 706314559, 711263525, 716185713,
    721080937, 725949013, 730789757, 735602987, 740388522, 745146182,
    749875788, 754577161, 759250125, 763894504, 768510122, 773096806,
    777654384, 782182683, 786681534, 791150767, 795590213, 799999706,
    804379079, 808728167, 813046808, 817334838, 821592095, 825818421,
    830013654, 834177638, 838310216, 842411232, 846480531, 850517961,
    854523370, 858496606, 862437520, 866345964, 870221790, 874064853,
    877875009, 881652112, 885396022, 889106597, 892783698, 896427186,
    900036924, 903612776, 907154608, 910662286, 914135678, 917574653,
    920979082, 924348837, 927683790, 930983817, 934248793, 937478595,
    940673101, 943832191, 946955747, 950043650, 953095785, 956112036,
    959092290, 962036435, 964944360, 967815955, 970651112, 973449725,
    976211688, 978936898, 981625251, 984276646, 986890984, 989468165,
    992008094, 994510675, 996975812, 999403415, 1001793390, 1004145648,
    1006460100, 1008736660, 1010975242, 1013175761, 1015338134, 1017462281,
    1019548121, 1021595575, 1023604567, 1025575020, 1027506862, 1029400018,
    1031254418, 1033069992, 1034846671, 1036584389, 1038283080, 1039942680,
    1041563127, 1043144360, 1044686319, 1046188946, 1047652185, 1049075980,
    1050460278, 1051805027, 1053110176, 1054375676, 1055601479, 1056787540,
    1057933813, 1059040255, 1060106826, 1061133483, 1062120190, 1063066909,
    1063973603, 1064840240, 1065666786, 1066453210, 1067199483, 1067905576,
    1068571464, 1069197120, 1069782521, 1070327646, 1070832474, 1071296985,
    1071721163, 1072104991, 1072448455, 1072751542, 1073014240, 1073236540,
    1073418433, 1073559913, 1073660973, 1073721611, 1073741824,
};

/* ATAN_Q30[i] = round(2^30 atan(i / 512)), i = 0..512, stored bit-exactly in two parts to
 * save flash (1286 bytes instead of 2052): every 8th entry in ATAN_ANCHOR_Q30[i / 8], and for
 * every entry the int16 residual against the chord between its two anchors,
 *   ATAN_Q30[i] = A[j] + (((A[j+1] - A[j]) * r) >> 3) + ATAN_RESID[i], j = i / 8, r = i % 8
 * (|residual| <= 21281 < 2^15: h^2/8 * max|atan''| over 8 cells). atan_q30() rebuilds an entry. */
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
static const int16_t ATAN_RESID[513] = {
    0, 168, 321, 440, 512, 521, 448, 280, 0, 615,
    1087, 1399, 1535, 1479, 1215, 728, 0, 1061, 1851, 2353,
    2552, 2432, 1978, 1172, 0, 1504, 2609, 3300, 3562, 3380,
    2735, 1614, 0, 1942, 3360, 4239, 4563, 4316, 3484, 2050,
    0, 2375, 4101, 5164, 5549, 5241, 4223, 2481, 0, 2800,
    4830, 6075, 6520, 6151, 4950, 2905, 0, 3218, 5546, 6969,
    7473, 7043, 5663, 3321, 0, 3627, 6246, 7843, 8404, 7915,
    6361, 3727, 0, 4025, 6929, 8696, 9312, 8766, 7041, 4124,
    0, 4413, 7593, 9524, 10196, 9593, 7701, 4509, 0, 4789,
    8236, 10327, 11051, 10393, 8340, 4880, 0, 5152, 8857, 11102,
    11876, 11165, 8958, 5240, 0, 5501, 9454, 11849, 12671, 11910,
    9552, 5587, 0, 5837, 10029, 12565, 13433, 12623, 10121, 5917,
    0, 6157, 10576, 13249, 14161, 13304, 10666, 6234, 0, 6462,
    11099, 13900, 14855, 13953, 11183, 6536, 0, 6752, 11595, 14518,
    15513, 14569, 11675, 6822, 0, 7026, 12063, 15103, 16135, 15150,
    12139, 7092, 0, 7285, 12505, 15653, 16720, 15696, 12575, 7345,
    0, 7525, 12916, 16166, 17266, 16208, 12982, 7583, 0, 7750,
    13302, 16647, 17776, 16685, 13364, 7805, 0, 7960, 13659, 17092,
    18249, 17127, 13716, 8009, 0, 8153, 13988, 17501, 18685, 17534,
    14040, 8197, 0, 8328, 14289, 17877, 19085, 17907, 14338, 8371,
    0, 8490, 14564, 18218, 19447, 18246, 14607, 8527, 0, 8635,
    14811, 18526, 19774, 18551, 14850, 8668, 0, 8765, 15033, 18801,
    20066, 18822, 15066, 8794, 0, 8878, 15228, 19044, 20323, 19063,
    15258, 8905, 0, 8978, 15398, 19256, 20549, 19273, 15424, 9002,
    0, 9065, 15545, 19438, 20741, 19451, 15567, 9084, 0, 9137,
    15668, 19591, 20902, 19602, 15686, 9153, 0, 9196, 15768, 19715,
    21033, 19723, 15782, 9209, 0, 9242, 15846, 19811, 21135, 19818,
    15857, 9252, 0, 9277, 15904, 19882, 21210, 19886, 15911, 9282,
    0, 9298, 15941, 19928, 21257, 19930, 15946, 9302, 0, 9310,
    15960, 19951, 21281, 19951, 15961, 9311, 0, 9310, 15960, 19950,
    21280, 19949, 15959, 9310, 0, 9301, 15944, 19929, 21256, 19927,
    15941, 9299, 0, 9284, 15912, 19888, 21211, 19883, 15905, 9276,
    0, 9255, 15864, 19826, 21145, 19821, 15854, 9247, 0, 9219,
    15801, 19749, 21061, 19741, 15790, 9210, 0, 9177, 15727, 19654,
    20959, 19645, 15713, 9164, 0, 9125, 15638, 19543, 20840, 19533,
    15622, 9111, 0, 9066, 15538, 19417, 20706, 19406, 15520, 9051,
    0, 9003, 15429, 19280, 20559, 19268, 15409, 8986, 0, 8934,
    15309, 19129, 20397, 19116, 15288, 8915, 0, 8858, 15179, 18967,
    20224, 18953, 15157, 8838, 0, 8778, 15042, 18795, 20040, 18780,
    15018, 8758, 0, 8693, 14896, 18612, 19845, 18596, 14871, 8671,
    0, 8604, 14743, 18421, 19641, 18405, 14717, 8581, 0, 8513,
    14586, 18223, 19429, 18206, 14558, 8488, 0, 8417, 14421, 18018,
    19210, 18000, 14394, 8392, 0, 8318, 14252, 17806, 18984, 17788,
    14224, 8293, 0, 8217, 14079, 17590, 18752, 17571, 14050, 8192,
    0, 8114, 13902, 17367, 18515, 17349, 13871, 8087, 0, 8008,
    13720, 17141, 18274, 17123, 13690, 7982, 0, 7902, 13537, 16912,
    18029, 16893, 13506, 7874, 0, 7793, 13351, 16679, 17780, 16660,
    13320, 7766, 0, 7684, 13164, 16445, 17530, 16425, 13133, 7656,
    0, 7573, 12974, 16208, 17278, 16188, 12943, 7546, 0, 7461,
    12783, 15969, 17023, 15949, 12751, 7433, 0, 7350, 12592, 15730,
    16768, 15710, 12560, 7323, 0, 7239, 12401, 15490, 16512, 15471,
    12368, 7210, 0
};

/* ATAN_Q30[i] for i in 0..512, exactly. The chord term is non-negative (atan rises) and
 * below 2^21 * 8 before the shift. */
static int32_t atan_q30(uint32_t i)
{
    const uint32_t j = i >> 3, r = i & 7u;
    int32_t a = ATAN_ANCHOR_Q30[j];
    if (r != 0u) {
        a += (int32_t)(((uint32_t)(ATAN_ANCHOR_Q30[j + 1u] - a) * r) >> 3);
    }
    return a + ATAN_RESID[i];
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
static void sincos_phase_q30(uint64_t phase, int64_t *s, int64_t *c)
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
    int64_t sa = SIN_Q30[idx];          /* sin of the cell start */
    int64_t ca = SIN_Q30[256u - idx];   /* cos of the cell start */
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
void q16_sincos(q16_t rad, q16_t *s, q16_t *c)
{
    int64_t s30;
    int64_t c30;
    sincos_phase_q30(phase_of(rad), &s30, &c30);
    *s = (q16_t)fix_rshift_round_s64(s30, 14u);
    *c = (q16_t)fix_rshift_round_s64(c30, 14u);
}

/* Scaling and overflow: as q16_sincos. */
q16_t q16_sin(q16_t rad)
{
    q16_t s;
    q16_t c;
    q16_sincos(rad, &s, &c);
    return s;
}

/* cos x = sin(x + quarter turn): the quarter turn is added exactly to the
 * phase (mod 2^64). Scaling and overflow: as q16_sincos. */
q16_t q16_cos(q16_t rad)
{
    int64_t s30;
    int64_t c30;
    sincos_phase_q30(phase_of(rad) + ((uint64_t)1 << 62), &s30, &c30);
    return (q16_t)fix_rshift_round_s64(s30, 14u);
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
