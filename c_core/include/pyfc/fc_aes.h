/* fc_aes.h - AES-128 block encryption (FIPS-197) and AES-128-CMAC (NIST SP
 * 800-38B, RFC 4493): the built-in MAC of authenticated frames (fc_secoc.h).
 *
 * Byte-oriented (S-box table and xtime), constant tables only, no heap, no
 * decryption (CMAC needs none). Not hardened against cache-timing or power
 * analysis: a firmware that needs that supplies its own MAC (hardware AES)
 * through fc_secoc_init_custom. */
#ifndef PYFC_FC_AES_H
#define PYFC_FC_AES_H

#include "fc_config.h" /* size_t, uint8_t */
#include "fc_status.h"

#define FC_AES_BLOCK 16
#define FC_AES_KEY 16

typedef struct {
    uint8_t rk[11 * FC_AES_BLOCK]; /* the expanded key: 11 round keys */
    uint8_t ready;                 /* 1 after fc_aes128_init */
} fc_aes128;

typedef struct {
    fc_aes128 aes;
    uint8_t k1[FC_AES_BLOCK], k2[FC_AES_BLOCK]; /* the subkeys, derived at init */
} fc_cmac;

/* Key expansion. FC_E_NULL on a NULL pointer (*a untouched). */
fc_status fc_aes128_init(fc_aes128 *a, const uint8_t key[FC_AES_KEY]);

/* out = AES-128(key, in); in and out may be the same buffer. */
fc_status fc_aes128_encrypt(const fc_aes128 *a, const uint8_t in[FC_AES_BLOCK], uint8_t out[FC_AES_BLOCK]);

/* The key schedule and the subkeys K1, K2 (RFC 4493 2.3). */
fc_status fc_cmac_init(fc_cmac *c, const uint8_t key[FC_AES_KEY]);

/* mac = AES-CMAC(key, msg[0..len-1]), any len including 0 (msg may then be NULL). */
fc_status fc_cmac_compute(const fc_cmac *c, const uint8_t *msg, size_t len, uint8_t mac[FC_AES_BLOCK]);

#endif /* PYFC_FC_AES_H */
