/* fc_aes.c - AES-128 encryption (FIPS-197) and AES-128-CMAC (SP 800-38B / RFC 4493). */
#include "pyfc/fc_aes.h"

static const uint8_t SBOX[256] = {
    0x63, 0x7c, 0x77, 0x7b, 0xf2, 0x6b, 0x6f, 0xc5, 0x30, 0x01, 0x67, 0x2b, 0xfe, 0xd7, 0xab, 0x76,
    0xca, 0x82, 0xc9, 0x7d, 0xfa, 0x59, 0x47, 0xf0, 0xad, 0xd4, 0xa2, 0xaf, 0x9c, 0xa4, 0x72, 0xc0,
    0xb7, 0xfd, 0x93, 0x26, 0x36, 0x3f, 0xf7, 0xcc, 0x34, 0xa5, 0xe5, 0xf1, 0x71, 0xd8, 0x31, 0x15,
    0x04, 0xc7, 0x23, 0xc3, 0x18, 0x96, 0x05, 0x9a, 0x07, 0x12, 0x80, 0xe2, 0xeb, 0x27, 0xb2, 0x75,
    0x09, 0x83, 0x2c, 0x1a, 0x1b, 0x6e, 0x5a, 0xa0, 0x52, 0x3b, 0xd6, 0xb3, 0x29, 0xe3, 0x2f, 0x84,
    0x53, 0xd1, 0x00, 0xed, 0x20, 0xfc, 0xb1, 0x5b, 0x6a, 0xcb, 0xbe, 0x39, 0x4a, 0x4c, 0x58, 0xcf,
    0xd0, 0xef, 0xaa, 0xfb, 0x43, 0x4d, 0x33, 0x85, 0x45, 0xf9, 0x02, 0x7f, 0x50, 0x3c, 0x9f, 0xa8,
    0x51, 0xa3, 0x40, 0x8f, 0x92, 0x9d, 0x38, 0xf5, 0xbc, 0xb6, 0xda, 0x21, 0x10, 0xff, 0xf3, 0xd2,
    0xcd, 0x0c, 0x13, 0xec, 0x5f, 0x97, 0x44, 0x17, 0xc4, 0xa7, 0x7e, 0x3d, 0x64, 0x5d, 0x19, 0x73,
    0x60, 0x81, 0x4f, 0xdc, 0x22, 0x2a, 0x90, 0x88, 0x46, 0xee, 0xb8, 0x14, 0xde, 0x5e, 0x0b, 0xdb,
    0xe0, 0x32, 0x3a, 0x0a, 0x49, 0x06, 0x24, 0x5c, 0xc2, 0xd3, 0xac, 0x62, 0x91, 0x95, 0xe4, 0x79,
    0xe7, 0xc8, 0x37, 0x6d, 0x8d, 0xd5, 0x4e, 0xa9, 0x6c, 0x56, 0xf4, 0xea, 0x65, 0x7a, 0xae, 0x08,
    0xba, 0x78, 0x25, 0x2e, 0x1c, 0xa6, 0xb4, 0xc6, 0xe8, 0xdd, 0x74, 0x1f, 0x4b, 0xbd, 0x8b, 0x8a,
    0x70, 0x3e, 0xb5, 0x66, 0x48, 0x03, 0xf6, 0x0e, 0x61, 0x35, 0x57, 0xb9, 0x86, 0xc1, 0x1d, 0x9e,
    0xe1, 0xf8, 0x98, 0x11, 0x69, 0xd9, 0x8e, 0x94, 0x9b, 0x1e, 0x87, 0xe9, 0xce, 0x55, 0x28, 0xdf,
    0x8c, 0xa1, 0x89, 0x0d, 0xbf, 0xe6, 0x42, 0x68, 0x41, 0x99, 0x2d, 0x0f, 0xb0, 0x54, 0xbb, 0x16};

static uint8_t xtime(uint8_t b)
{
    return (uint8_t)((unsigned)(b << 1) ^ ((b & 0x80u) ? 0x1Bu : 0u));
}

fc_status fc_aes128_init(fc_aes128 *a, const uint8_t key[FC_AES_KEY])
{
    if (!a || !key)
        return FC_E_NULL;
    uint8_t *w = a->rk;
    for (int i = 0; i < FC_AES_KEY; i++)
        w[i] = key[i];
    uint8_t rcon = 1;
    for (int i = 4; i < 44; i++) { /* FIPS-197 5.2, a word = 4 bytes */
        uint8_t t[4] = {w[4 * i - 4], w[4 * i - 3], w[4 * i - 2], w[4 * i - 1]};
        if (i % 4 == 0) {
            const uint8_t t0 = t[0];
            t[0] = (uint8_t)(SBOX[t[1]] ^ rcon);
            t[1] = SBOX[t[2]];
            t[2] = SBOX[t[3]];
            t[3] = SBOX[t0];
            rcon = xtime(rcon);
        }
        for (int j = 0; j < 4; j++)
            w[4 * i + j] = (uint8_t)(w[4 * i - 16 + j] ^ t[j]);
    }
    a->ready = 1;
    return FC_OK;
}

fc_status fc_aes128_encrypt(const fc_aes128 *a, const uint8_t in[FC_AES_BLOCK], uint8_t out[FC_AES_BLOCK])
{
    if (!a || !in || !out)
        return FC_E_NULL;
    if (a->ready != 1)
        return FC_E_NOT_INITIALISED;
    uint8_t s[FC_AES_BLOCK]; /* column-major, as FIPS-197: s[r + 4 c] */
    for (int i = 0; i < FC_AES_BLOCK; i++)
        s[i] = (uint8_t)(in[i] ^ a->rk[i]);
    for (int round = 1; round <= 10; round++) {
        uint8_t t[FC_AES_BLOCK];
        for (int c = 0; c < 4; c++) /* SubBytes and ShiftRows: row r moves left by r */
            for (int r = 0; r < 4; r++)
                t[r + 4 * c] = SBOX[s[r + 4 * ((c + r) % 4)]];
        if (round < 10) {
            for (int c = 0; c < 4; c++) { /* MixColumns */
                uint8_t *col = &t[4 * c];
                const uint8_t a0 = col[0], a1 = col[1], a2 = col[2], a3 = col[3];
                const uint8_t all = (uint8_t)(a0 ^ a1 ^ a2 ^ a3);
                col[0] = (uint8_t)(a0 ^ all ^ xtime((uint8_t)(a0 ^ a1)));
                col[1] = (uint8_t)(a1 ^ all ^ xtime((uint8_t)(a1 ^ a2)));
                col[2] = (uint8_t)(a2 ^ all ^ xtime((uint8_t)(a2 ^ a3)));
                col[3] = (uint8_t)(a3 ^ all ^ xtime((uint8_t)(a3 ^ a0)));
            }
        }
        for (int i = 0; i < FC_AES_BLOCK; i++)
            s[i] = (uint8_t)(t[i] ^ a->rk[16 * round + i]);
    }
    for (int i = 0; i < FC_AES_BLOCK; i++)
        out[i] = s[i];
    return FC_OK;
}

/* RFC 4493 2.3: a left shift by one bit, xor Rb = 0x87 if the top bit was set */
static void dbl(const uint8_t in[FC_AES_BLOCK], uint8_t out[FC_AES_BLOCK])
{
    const uint8_t carry = (uint8_t)(in[0] >> 7);
    for (int i = 0; i < FC_AES_BLOCK - 1; i++)
        out[i] = (uint8_t)((unsigned)(in[i] << 1) | (unsigned)(in[i + 1] >> 7));
    out[FC_AES_BLOCK - 1] = (uint8_t)((unsigned)(in[FC_AES_BLOCK - 1] << 1) ^ (carry ? 0x87u : 0u));
}

fc_status fc_cmac_init(fc_cmac *c, const uint8_t key[FC_AES_KEY])
{
    if (!c || !key)
        return FC_E_NULL;
    (void)fc_aes128_init(&c->aes, key); /* in place: no key schedule copied on the stack */
    uint8_t l[FC_AES_BLOCK] = {0};
    (void)fc_aes128_encrypt(&c->aes, l, l);
    dbl(l, c->k1);
    dbl(c->k1, c->k2);
    return FC_OK;
}

fc_status fc_cmac_compute(const fc_cmac *c, const uint8_t *msg, size_t len, uint8_t mac[FC_AES_BLOCK])
{
    if (!c || !mac || (!msg && len > 0))
        return FC_E_NULL;
    if (c->aes.ready != 1)
        return FC_E_NOT_INITIALISED;
    /* n blocks, the last one complete (xor K1) or padded with 10..0 (xor K2); len 0: one padded block */
    const size_t n = len == 0 ? 1 : (len + FC_AES_BLOCK - 1) / FC_AES_BLOCK;
    const size_t last = (n - 1) * FC_AES_BLOCK;
    uint8_t x[FC_AES_BLOCK] = {0};
    for (size_t b = 0; b + 1 < n; b++) {
        for (int i = 0; i < FC_AES_BLOCK; i++)
            x[i] = (uint8_t)(x[i] ^ msg[b * FC_AES_BLOCK + (size_t)i]);
        (void)fc_aes128_encrypt(&c->aes, x, x);
    }
    const size_t rest = len - last;
    const uint8_t *k = rest == FC_AES_BLOCK ? c->k1 : c->k2;
    for (size_t i = 0; i < FC_AES_BLOCK; i++) {
        const uint8_t m = i < rest ? msg[last + i] : (i == rest ? 0x80u : 0u);
        x[i] = (uint8_t)(x[i] ^ m ^ k[i]);
    }
    (void)fc_aes128_encrypt(&c->aes, x, x);
    for (int i = 0; i < FC_AES_BLOCK; i++)
        mac[i] = x[i];
    return FC_OK;
}
