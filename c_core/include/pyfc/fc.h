/* fc.h - the public interface of the pyfc C core (one include for firmware). */
#ifndef PYFC_FC_H
#define PYFC_FC_H

#include "fc_config.h"
#include "fc_status.h"
#include "fc_fuzzy.h"
#include "fc_quantizer.h"
#include "fc_agent.h"
#include "fc_expr.h"
#include "fc_plant.h"
#include "fc_can.h"
#include "fc_can_link.h"
#include "fc_aes.h"
#include "fc_secoc.h"

#endif /* PYFC_FC_H */
