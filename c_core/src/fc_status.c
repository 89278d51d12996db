/* fc_status.c - status messages. */
#include "pyfc/fc_status.h"

#define FC_STATUS_MSG_ITEM(name, msg) msg,
#define FC_STATUS_NAME_ITEM(name, msg) #name,
static const char *const fc_status_messages[] = {FC_STATUS_LIST(FC_STATUS_MSG_ITEM)};
static const char *const fc_status_names[] = {FC_STATUS_LIST(FC_STATUS_NAME_ITEM)};

const char *fc_status_message(int status)
{
    if (status < 0 || status >= (int)FC_STATUS_COUNT)
        return "unknown status code";
    return fc_status_messages[status];
}

const char *fc_status_name(int status)
{
    if (status < 0 || status >= (int)FC_STATUS_COUNT)
        return "FC_E_UNKNOWN";
    return fc_status_names[status];
}
